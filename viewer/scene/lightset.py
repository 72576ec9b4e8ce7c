"""Punctual lights as columns of numpy arrays, and procedural light rigs animated vectorised.

A scene with a thousand moving lights must not build a thousand Python objects per frame:
`ProceduralLights.at(t)` evaluates every path at once, and `LightColumns` carries the result to
the renderer as arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class LightColumns:
    """K point and spot lights, world space, float64. Intensity as in viewer.scene.model.Light."""

    position: np.ndarray  # (K, 3)
    color: np.ndarray  # (K, 3)
    intensity: np.ndarray  # (K,)
    range: np.ndarray  # (K,), inf where the light has none
    is_spot: np.ndarray  # (K,) bool
    direction: np.ndarray  # (K, 3) the way the light travels
    inner: np.ndarray  # (K,) radians
    outer: np.ndarray  # (K,) radians

    def __len__(self) -> int:
        return len(self.intensity)

    @classmethod
    def empty(cls) -> "LightColumns":
        z3, z = np.zeros((0, 3)), np.zeros(0)
        return cls(z3, z3, z, z, np.zeros(0, bool), z3, z, z)

    @classmethod
    def from_lights(cls, lights) -> "LightColumns":
        ls = [l for l in lights if l.type in ("point", "spot")]
        if not ls:
            return cls.empty()
        f = lambda attr: np.array([getattr(l, attr) for l in ls], dtype=np.float64)
        return cls(f("position"), f("color"), f("intensity"),
                   np.array([l.range if l.range is not None else np.inf for l in ls], dtype=np.float64),
                   np.array([l.type == "spot" for l in ls]), f("direction"), f("inner_cone"), f("outer_cone"))

    @classmethod
    def concat(cls, parts: list["LightColumns"]) -> "LightColumns":
        parts = [p for p in parts if len(p)]
        if not parts:
            return cls.empty()
        if len(parts) == 1:
            return parts[0]
        return cls(*(np.concatenate([getattr(p, f) for p in parts]) for f in cls.__dataclass_fields__))


@dataclass
class ProceduralLights:
    """N lights, each drifting on its own Lissajous path inside a box; spots point down and sway.
    Deterministic for a seed: the same t gives the same lights."""

    base: np.ndarray  # (N, 3) centre of each path
    amplitude: np.ndarray  # (N, 3)
    frequency: np.ndarray  # (N, 3) radians per second
    phase: np.ndarray  # (N, 3)
    color: np.ndarray
    intensity: np.ndarray
    range: np.ndarray
    is_spot: np.ndarray
    inner: np.ndarray
    outer: np.ndarray
    lo: np.ndarray  # (3,) the box the lights stay in
    hi: np.ndarray

    @classmethod
    def make(cls, count: int, lo, hi, seed: int = 1, radius=(1.5, 3.5), intensity=(0.4, 1.6),
             spot_share: float = 0.25, speed: float = 0.6) -> "ProceduralLights":
        rng = np.random.default_rng(seed)
        lo, hi = np.asarray(lo, float), np.asarray(hi, float)
        n = int(count)
        hue = rng.random(n)
        color = _hsv_to_rgb(hue, 0.35 + 0.5 * rng.random(n), np.ones(n))
        spot = rng.random(n) < spot_share
        outer = np.radians(20 + 25 * rng.random(n))
        return cls(
            base=lo + rng.random((n, 3)) * (hi - lo),
            amplitude=(hi - lo) * (0.03 + 0.1 * rng.random((n, 3))),
            frequency=speed * (0.3 + rng.random((n, 3))),
            phase=rng.random((n, 3)) * 2 * np.pi,
            color=color,
            intensity=rng.uniform(*intensity, n),
            range=rng.uniform(*radius, n),
            is_spot=spot,
            inner=outer * 0.6,
            outer=outer,
            lo=lo,
            hi=hi,
        )

    def __len__(self) -> int:
        return len(self.intensity)

    def at(self, t: float) -> LightColumns:
        wave = np.sin(self.frequency * t + self.phase)
        position = np.clip(self.base + self.amplitude * wave, self.lo, self.hi)
        sway = 0.35 * np.cos(self.frequency[:, ::-1] * t + self.phase[:, ::-1])
        direction = np.stack([sway[:, 0], -np.ones(len(self)), sway[:, 2]], axis=1)
        direction /= np.linalg.norm(direction, axis=1, keepdims=True)
        return LightColumns(position, self.color, self.intensity, self.range, self.is_spot, direction, self.inner, self.outer)


def _hsv_to_rgb(h, s, v) -> np.ndarray:
    i = np.floor(h * 6.0).astype(int) % 6
    f = h * 6.0 - np.floor(h * 6.0)
    p, q, t = v * (1 - s), v * (1 - s * f), v * (1 - s * (1 - f))
    table = np.stack([np.stack(c, axis=1) for c in ((v, t, p), (q, v, p), (p, v, t), (p, q, v), (t, p, v), (v, p, q))])
    return table[i, np.arange(len(h))]
