"""Light records for the GPU, built vectorised from the scene's lights.

Each punctual light becomes one 16-float record (see PunctualLight in shaders/common/lights.glsl),
camera-relative, in float64 until the final cast. Volumes are frustum-culled here, and split
into spheres (point lights and spots wider than MAX_CONE_DEG) and cones (other spots).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from viewer.render.camera import frustum_planes


RECORD_FLOATS = 16
MAX_CONE_DEG = 60.0  # wider spots are bounded by a sphere: a cone that wide is mostly base
MIN_DISTANCE_FRACTION = 1e-3  # inverse-square is evaluated no closer than range * this
RANGE_CUTOFF = 1e-3  # without a range, the volume ends where intensity / d^2 falls to this


def effective_range(intensity_rgb_max: np.ndarray, ranges: np.ndarray) -> np.ndarray:
    """The range a volume uses: the light's own, or, where it has none (infinite), the distance
    at which its unwindowed inverse-square falloff drops to RANGE_CUTOFF."""
    derived = np.sqrt(np.maximum(intensity_rgb_max, 0.0) / RANGE_CUTOFF)
    r = np.where(np.isfinite(ranges) & (ranges > 0), ranges, derived)
    return np.where(np.isfinite(ranges) & (ranges <= 0), 0.0, r)


@dataclass
class LightArrays:
    """Punctual lights as columns (world space, float64)."""

    position: np.ndarray  # (K, 3)
    radiance: np.ndarray  # (K, 3) colour * intensity
    range: np.ndarray  # (K,) effective range
    is_spot: np.ndarray  # (K,) bool
    direction: np.ndarray  # (K, 3) unit, the way light travels
    cos_inner: np.ndarray
    cos_outer: np.ndarray

    @classmethod
    def from_columns(cls, c, intensity_scale: float = 1.0) -> "LightArrays":
        """From viewer.scene.lightset.LightColumns (or anything with the same arrays)."""
        if len(c) == 0:
            z3, z = np.zeros((0, 3)), np.zeros(0)
            return cls(z3, z3, z, np.zeros(0, bool), z3, z, z)
        rad = c.color * (c.intensity * intensity_scale)[:, None]
        d = unit_directions(c.direction)
        outer = np.clip(c.outer, 1e-4, np.pi / 2)
        inner = np.clip(c.inner, 0.0, outer)
        return cls(np.asarray(c.position, np.float64), rad, effective_range(rad.max(axis=1), np.asarray(c.range, np.float64)),
                   np.asarray(c.is_spot, bool), d, np.cos(inner), np.cos(outer))

    @classmethod
    def from_lights(cls, lights, intensity_scale: float = 1.0) -> "LightArrays":
        from viewer.scene.lightset import LightColumns

        return cls.from_columns(LightColumns.from_lights(lights), intensity_scale)

    def __len__(self) -> int:
        return len(self.range)

    def records(self, camera_position: np.ndarray) -> np.ndarray:
        """(K, 16) float32 records, camera-relative."""
        k = len(self)
        out = np.zeros((k, RECORD_FLOATS), dtype=np.float64)
        out[:, 0:3] = self.position - camera_position
        out[:, 3] = self.range
        out[:, 4:7] = self.radiance
        out[:, 7] = self.is_spot
        out[:, 8:11] = self.direction
        scale = 1.0 / np.maximum(1e-3, self.cos_inner - self.cos_outer)
        out[:, 11] = np.where(self.is_spot, scale, 0.0)
        out[:, 12] = np.where(self.is_spot, -self.cos_outer * scale, 0.0)
        out[:, 13] = np.maximum(self.range * MIN_DISTANCE_FRACTION, 1e-30)
        cone = self.is_spot & (self.cos_outer > np.cos(np.radians(MAX_CONE_DEG)))
        out[:, 14] = np.where(cone, np.tan(np.arccos(np.clip(self.cos_outer, -1, 1))), 0.0)
        return out.astype(np.float32)


class LightPacker:
    """Records for the GPU, frame after frame, at the cost of the parts that move.

    A block's constant columns (colour x intensity, range, cone terms) are packed once into a
    template, keyed by the identity of the block's arrays and the intensity scale; each frame
    only writes positions (camera-relative) and directions into a copy."""

    def __init__(self):
        self._templates: dict = {}

    def records(self, parts, camera_position: np.ndarray, intensity_scale: float = 1.0) -> np.ndarray:
        blocks = [self._block(p, camera_position, intensity_scale) for p in parts if len(p)]
        if not blocks:
            return np.zeros((0, RECORD_FLOATS), np.float32)
        return blocks[0] if len(blocks) == 1 else np.concatenate(blocks)

    def _block(self, c, camera_position, scale) -> np.ndarray:
        key = (id(c.color), id(c.intensity), id(c.range), id(c.is_spot), id(c.outer), id(c.inner), len(c), float(scale))
        entry = self._templates.get(key)
        if entry is None or entry[0] is not c.color:
            if len(self._templates) > 16:
                self._templates.clear()
            template = LightArrays.from_columns(c, scale).records(np.zeros(3))
            entry = self._templates[key] = (c.color, template)  # holding c.color keeps its id unique
        rec = entry[1].copy()
        rec[:, 0:3] = np.asarray(c.position, np.float64) - camera_position
        rec[:, 8:11] = unit_directions(c.direction)
        return rec


def unit_directions(d) -> np.ndarray:
    """(N, 3) directions normalised; a zero direction becomes -Z, glTF's default for spots."""
    d = np.asarray(d, np.float64)
    n = np.linalg.norm(d, axis=1, keepdims=True)
    return np.where(n > 0, d / np.where(n > 0, n, 1.0), [[0.0, 0.0, -1.0]])


def bounding_spheres(records: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """What each light can reach, as a sphere: the range sphere, or the sphere around the cone
    of a spot narrower than 45 degrees (as light_bounds in shaders/common/light_record.glsl)."""
    t = records[:, 14]
    narrow = (t > 0) & (t <= 1)
    r = np.where(narrow, records[:, 3] * (1 + t * t) * 0.5, records[:, 3])
    centre = records[:, 0:3] + np.where(narrow[:, None], records[:, 8:11] * r[:, None], 0.0)
    return centre, r


def visible(records: np.ndarray, view_proj_rel: np.ndarray) -> np.ndarray:
    """Mask of lights whose bounding sphere touches the frustum (and that can emit at all)."""
    if len(records) == 0:
        return np.zeros(0, bool)
    planes = frustum_planes(view_proj_rel).astype(np.float32)
    centre, radius = bounding_spheres(records)
    dist = centre @ planes[:, :3].T + planes[:, 3]
    inside = (dist >= -radius[:, None]).all(axis=1)
    emits = (radius > 0) & (records[:, 4:7].max(axis=1) > 0) & np.isfinite(records).all(axis=1)
    return inside & emits


# ---- volume meshes ------------------------------------------------------------------------


def icosphere(subdivisions: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """A sphere mesh scaled so that its faces lie outside the unit sphere (inradius = 1)."""
    t = (1.0 + 5**0.5) / 2.0
    v = np.array([[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t], [0, -1, -t], [0, 1, -t],
                  [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]], dtype=np.float64)
    f = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4], [11, 10, 2],
                  [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5],
                  [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]])
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    for _ in range(subdivisions):
        verts = list(v)
        cache: dict[tuple, int] = {}

        def mid(a: int, b: int) -> int:
            key = (min(a, b), max(a, b))
            if key not in cache:
                m = (verts[a] + verts[b]) / 2.0
                verts.append(m / np.linalg.norm(m))
                cache[key] = len(verts) - 1
            return cache[key]

        nf = []
        for a, b, c in f:
            ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
            nf += [[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]
        v, f = np.array(verts), np.array(nf)
    # Distance from the centre to each face plane; scale so the nearest plane is at 1.
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    inradius = np.abs(np.sum(n * v[f[:, 0]], axis=1)).min()
    return (v / inradius).astype(np.float32), f.astype(np.uint32)


def cone(segments: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """A closed cone, apex at the origin, axis +Z, base at z = 1 with a base polygon that
    circumscribes the unit circle (so the true cone of radius 1 lies inside)."""
    r = 1.0 / np.cos(np.pi / segments)
    ang = np.arange(segments) * 2 * np.pi / segments
    ring = np.stack([r * np.cos(ang), r * np.sin(ang), np.ones(segments)], axis=1)
    v = np.vstack([[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], ring])
    f = []
    for i in range(segments):
        a, b = 2 + i, 2 + (i + 1) % segments
        f.append([0, b, a])  # side, outward
        f.append([1, a, b])  # base cap, facing +Z
    return v.astype(np.float32), np.array(f, dtype=np.uint32)
