"""KHR_texture_transform: offset, rotation and scale of a texture's UVs as one 3x3 matrix, in the
viewer's UV convention (v = 0 at the bottom of the image; glTF's v runs down it)."""

from __future__ import annotations

import numpy as np

FLIP_V = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 1.0], [0.0, 0.0, 1.0]])  # v -> 1 - v, its own inverse


def uv_matrix(offset=(0.0, 0.0), rotation: float = 0.0, scale=(1.0, 1.0)) -> np.ndarray:
    """The extension's T * R * S, which acts on glTF UVs, conjugated into v up."""
    (ox, oy), (sx, sy) = (float(v) for v in offset), (float(v) for v in scale)
    c, s = np.cos(float(rotation)), np.sin(float(rotation))
    m = np.array([[1.0, 0.0, ox], [0.0, 1.0, oy], [0.0, 0.0, 1.0]]) \
        @ np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]]) @ np.diag([sx, sy, 1.0])
    return FLIP_V @ m @ FLIP_V
