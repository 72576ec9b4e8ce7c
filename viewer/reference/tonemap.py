"""The display transform on the CPU in float64: exposure, ACES (Hill's fit), Reinhard or Khronos
PBR Neutral (from its specification), sRGB.
A second implementation of shaders/common/color.glsl and tonemap.frag, so that references made
in linear HDR (averaged sub-frames, say) can be shown exactly as the renderer shows an image."""

from __future__ import annotations

import numpy as np

TO_ACES = np.array([[0.59719, 0.35458, 0.04823], [0.07600, 0.90834, 0.01566], [0.02840, 0.13383, 0.83777]])
FROM_ACES = np.array([[1.60475, -0.53108, -0.07367], [-0.10208, 1.10813, -0.00605], [-0.00327, -0.07276, 1.07602]])


def aces(c: np.ndarray) -> np.ndarray:
    v = c @ TO_ACES.T
    v = (v * (v + 0.0245786) - 0.000090537) / (v * (0.983729 * v + 0.4329510) + 0.238081)
    return np.clip(v @ FROM_ACES.T, 0.0, 1.0)


def neutral(c: np.ndarray) -> np.ndarray:
    """Khronos PBR Neutral, as its specification (KhronosGroup/ToneMapping, PBR_Neutral) writes it."""
    start, desaturation = 0.8 - 0.04, 0.15
    x = c.min(axis=-1, keepdims=True)
    c = c - np.where(x < 0.08, x - 6.25 * x * x, 0.04)
    peak = c.max(axis=-1, keepdims=True)
    d = 1.0 - start
    rolling = np.maximum(peak, start)  # the rolloff is taken only at or above start (np.where computes both sides)
    new_peak = 1.0 - d * d / (rolling + d - start)
    scaled = c * new_peak / rolling
    g = 1.0 - 1.0 / (desaturation * (rolling - new_peak) + 1.0)
    rolled = scaled * (1 - g) + new_peak * g
    return np.clip(np.where(peak < start, c, rolled), 0.0, 1.0)


def srgb_encode(c: np.ndarray) -> np.ndarray:
    c = np.clip(c, 0.0, 1.0)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1 / 2.4) - 0.055)


def srgb_decode(c: np.ndarray) -> np.ndarray:
    return np.where(c <= 0.04045, c / 12.92, np.power((c + 0.055) / 1.055, 2.4))


def display(hdr: np.ndarray, exposure: float = 1.0, operator: str = "aces") -> np.ndarray:
    """(..., 3) linear HDR -> sRGB-encoded display values in [0, 1] (not quantised)."""
    c = np.clip(np.nan_to_num(np.asarray(hdr, dtype=np.float64), nan=0.0, posinf=3e38), 0.0, 3e38) * exposure
    c = np.clip(c, 0.0, 1e18)  # as shaders/tonemap.frag
    if operator == "aces":
        c = aces(c)
    elif operator == "reinhard":
        c = c / (1.0 + c)
    elif operator == "neutral":
        c = neutral(c)
    else:
        c = np.clip(c, 0.0, 1.0)
    return srgb_encode(c)
