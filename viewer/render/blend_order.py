"""Back-to-front order for alpha-blended surfaces (no GL).

`over` compositing is order-dependent, so blended instances are drawn farthest first, and inside
a small mesh its triangles are too ("per primitive where cheap"): sorting a few tens of
thousands of centroids is a millisecond of numpy, and only has to be redone when the eye moves
relative to the mesh. Bigger meshes keep their own order, the usual trade-off; order-independent
transparency would remove it at the cost of more memory per pixel.

Distances are measured from the eye, not along the view axis, so an order depends only on where
the eye is, not where it looks.
"""

from __future__ import annotations

import numpy as np

MAX_SORTED_TRIANGLES = 1 << 16


def instance_order(centres: np.ndarray) -> np.ndarray:
    """Indices of camera-relative instance centres (N, 3), farthest first; ties keep scene order."""
    d = np.einsum("ij,ij->i", centres, centres)
    return np.argsort(-d, kind="stable")


def local_eye(model_rel: np.ndarray) -> np.ndarray:
    """The eye (the origin of camera-relative space) in a mesh's own coordinates."""
    inv = np.linalg.inv(np.asarray(model_rel, dtype=np.float64))
    return inv[:3, 3]


def triangle_order(positions: np.ndarray, indices: np.ndarray, eye: np.ndarray) -> np.ndarray | None:
    """The mesh's index triples reordered farthest-first from `eye` (mesh space), or None where
    the mesh is too big to sort every time the eye moves."""
    tris = np.asarray(indices).reshape(-1, 3)
    if len(tris) > MAX_SORTED_TRIANGLES or len(tris) < 2:
        return None
    centroids = np.asarray(positions, dtype=np.float64)[tris].mean(axis=1) - eye
    d = np.einsum("ij,ij->i", centroids, centroids)
    return np.ascontiguousarray(tris[np.argsort(-d, kind="stable")], dtype=np.uint32)
