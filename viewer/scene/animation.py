"""glTF node animation as a function of time: T, R and S channels with LINEAR, STEP and
CUBICSPLINE interpolation (glTF 2.0, section 3.11 and Appendix C).

`NodeGraph.world(t)` gives every node's world matrix at time t in float64. Rotations between
keys are spherical (slerp along the shorter arc); cubic splines use the spec's Hermite form
with the in/out tangents scaled by the key interval, and cubic quaternions are normalised.
Before the first key the first value holds, after the last key the last one.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from viewer.scene import transforms

PATHS = ("translation", "rotation", "scale")  # what moves a node
WEIGHTS = "weights"  # morph target weights of the node's mesh
INTERPOLATIONS = ("LINEAR", "STEP", "CUBICSPLINE")


@dataclass(frozen=True)
class AnimationInfo:
    """What `viewer info` says of one glTF animation."""

    name: str
    duration: float
    channels: int
    nodes: int  # nodes it moves (translation, rotation, scale) ...
    joints: int  # ... of which joints of a skin
    weights: int  # nodes whose morph weights it drives
    playing: bool  # the first animation is the one played
    properties: int = 0  # other properties it drives (KHR_animation_pointer: materials, lights, cameras, visibility)


@dataclass
class Sampler:
    times: np.ndarray  # (K,) increasing
    values: np.ndarray  # (K, C), or (3K, C) for CUBICSPLINE: in-tangent, value, out-tangent
    interpolation: str = "LINEAR"

    def __call__(self, t: float, is_rotation: bool = False) -> np.ndarray:
        times = self.times
        cubic = self.interpolation == "CUBICSPLINE"
        vals = self.values.reshape(len(times), 3, -1)[:, 1] if cubic else self.values
        if t <= times[0] or len(times) == 1:
            return _finish(vals[0], is_rotation)
        if t >= times[-1]:
            return _finish(vals[-1], is_rotation)
        k = int(np.searchsorted(times, t, side="right")) - 1
        t0, t1 = times[k], times[k + 1]
        dt = t1 - t0
        u = (t - t0) / dt if dt > 0 else 0.0
        if self.interpolation == "STEP":
            return _finish(vals[k], is_rotation)
        if cubic:
            v = self.values.reshape(len(times), 3, -1)
            p0, m0 = v[k, 1], v[k, 2] * dt  # value and out-tangent of key k
            p1, m1 = v[k + 1, 1], v[k + 1, 0] * dt  # value and in-tangent of key k + 1
            u2, u3 = u * u, u * u * u
            out = (2 * u3 - 3 * u2 + 1) * p0 + (u3 - 2 * u2 + u) * m0 + (-2 * u3 + 3 * u2) * p1 + (u3 - u2) * m1
            return _finish(out, is_rotation)
        if is_rotation:
            return slerp(vals[k], vals[k + 1], u)
        return (1 - u) * vals[k] + u * vals[k + 1]


def _finish(v: np.ndarray, is_rotation: bool) -> np.ndarray:
    if not is_rotation:
        return np.asarray(v, dtype=np.float64)
    n = np.linalg.norm(v)
    return v / n if n > 0 else np.array([0.0, 0.0, 0.0, 1.0])


def slerp(a: np.ndarray, b: np.ndarray, u: float) -> np.ndarray:
    """Spherical interpolation of unit quaternions (x, y, z, w) along the shorter arc."""
    a = a / np.linalg.norm(a)
    b = b / np.linalg.norm(b)
    d = float(np.dot(a, b))
    if d < 0.0:
        b, d = -b, -d
    if d > 0.9995:  # nearly parallel: lerp is exact enough and avoids dividing by sin(0)
        q = a + u * (b - a)
        return q / np.linalg.norm(q)
    theta = np.arccos(d)
    s = np.sin(theta)
    return (np.sin((1 - u) * theta) / s) * a + (np.sin(u * theta) / s) * b


@dataclass
class Channel:
    node: int
    path: str
    sampler: Sampler


@dataclass
class NodeGraph:
    """glTF nodes: parent links and rest TRS (or matrix), plus the animation channels."""

    parents: list[int]  # -1 for roots
    rest: list[tuple]  # per node: (t, r, s) or ("matrix", M)
    channels: list[Channel] = field(default_factory=list)
    # KHR_animation_pointer channels of other properties (viewer.scene.property_animation), and
    # KHR_node_visibility's flags of the nodes that say false.
    properties: list = field(default_factory=list)
    visible: dict = field(default_factory=dict)

    @property
    def duration(self) -> float:
        return max((float(c.sampler.times[-1]) for c in list(self.channels) + list(self.properties)), default=0.0)

    @property
    def animated(self) -> bool:
        return bool(self.channels or self.properties)

    def moving_nodes(self) -> frozenset[int]:
        """Nodes whose world transform animates: the animated ones and their descendants. The
        frame plan asks every frame; the answer changes only with the channels."""
        cache = self.__dict__.get("_moving")
        if cache is None or cache[0] is not self.channels or cache[1] != len(self.channels):
            cache = self.__dict__["_moving"] = (self.channels, len(self.channels), frozenset(self._find_moving()))
        return cache[2]

    def morphing_nodes(self) -> frozenset[int]:
        """Nodes whose morph weights animate."""
        return frozenset(c.node for c in self.channels if c.path == WEIGHTS)

    def weights(self, node: int, t: float) -> np.ndarray | None:
        """The animated morph weights of a node at t, or None where no channel drives them."""
        for c in self._node_channels().get(node, ()):
            if c.path == WEIGHTS:
                return np.asarray(c.sampler(t), dtype=np.float64).reshape(-1)
        return None

    def _node_channels(self) -> dict[int, list[Channel]]:
        """Channels by node (a skeleton has hundreds: not scanned per node per frame)."""
        cache = self.__dict__.get("_by_node")
        if cache is None or cache[0] is not self.channels or cache[1] != len(self.channels):
            by_node: dict[int, list[Channel]] = {}
            for c in self.channels:
                by_node.setdefault(c.node, []).append(c)
            cache = self.__dict__["_by_node"] = (self.channels, len(self.channels), by_node)
        return cache[2]

    def _find_moving(self) -> set[int]:
        direct = {c.node for c in self.channels if c.path != WEIGHTS}
        moving = set()
        for i in range(len(self.parents)):
            j, seen = i, 0
            while j >= 0 and seen <= len(self.parents):  # a parent cycle must not hang us
                if j in direct:
                    moving.add(i)
                    break
                j, seen = self.parents[j], seen + 1
        return moving

    def local(self, node: int, t: float) -> np.ndarray:
        rest = self.rest[node]
        moved = any(c.path != WEIGHTS for c in self._node_channels().get(node, ()))
        if not moved:
            return self._rest_local(node)
        if isinstance(rest[0], str):  # ("matrix", M)
            tr, rot, sc = transforms.decompose(rest[1])
        else:
            tr, rot, sc = rest
        trs = {"translation": np.asarray(tr, float), "rotation": np.asarray(rot, float), "scale": np.asarray(sc, float)}
        for c in self._node_channels().get(node, ()):
            if c.path != WEIGHTS:
                trs[c.path] = c.sampler(t, c.path == "rotation")[:4 if c.path == "rotation" else 3]
        return transforms.trs(trs["translation"], trs["rotation"], trs["scale"])

    def _rest_local(self, node: int) -> np.ndarray:
        """A node's own transform at rest, made once (a large tree asks for it every frame)."""
        cache = self.__dict__.get("_rest_locals")
        if cache is None or cache[0] is not self.rest:
            cache = self.__dict__["_rest_locals"] = (self.rest, [None] * len(self.rest))
        found = cache[1][node]
        if found is None:
            rest = self.rest[node]
            found = cache[1][node] = rest[1] if isinstance(rest[0], str) else transforms.trs(*rest)
        return found

    def world_rest(self) -> list[np.ndarray]:
        """World matrices of the rest pose, the animation left out."""
        channels, self.channels = self.channels, []
        try:
            return self.world(0.0)
        finally:
            self.channels = channels

    def world(self, t: float) -> list[np.ndarray]:
        out: list[np.ndarray | None] = [None] * len(self.parents)

        def resolve(i: int, depth: int = 0) -> np.ndarray:
            if out[i] is None:
                p = self.parents[i]
                if depth > len(self.parents):
                    raise ValueError("the node hierarchy has a cycle")
                out[i] = (resolve(p, depth + 1) if p >= 0 else np.eye(4)) @ self.local(i, t)
            return out[i]

        for i in range(len(self.parents)):
            resolve(i)
        return out
