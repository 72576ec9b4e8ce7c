"""Where the shadow map looks: cascades fitted to the view and the scene, in float64 on the CPU.

Everything is camera-relative (the frame's origin is the camera), so that a scene 1e5 from the
origin keeps its precision. For each cascade, a slice [near_i, far_i] of the view's depth range:
- the depth range is the part of the view that the scene's bounds occupy (no texels for the sky);
- splits follow the "practical" scheme (Zhang et al. 2006): a blend of logarithmic and uniform;
- each slice's bounding sphere sets a square, rotation-invariant extent, snapped to whole texels
  in light space, so that the shadow does not shimmer as the camera turns or moves; where the
  scene's bounds are smaller than the slice (a small model in a wide view), they set it instead;
- the light-space depth spans the whole scene's bounds along the light, so that casters outside
  the view still cast.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from viewer.scene.transforms import box_corners

SPLIT_BLEND = 0.75  # 1: logarithmic splits, 0: uniform
MAX_CASCADES = 4


@dataclass
class Cascade:
    far: float  # the view depth where it ends
    clip: np.ndarray  # camera-relative world -> clip, for the rasteriser (the frame's depth convention)
    cull: np.ndarray  # the same in GL's convention (z in [-1, 1]), for frustum culling
    uv: tuple  # (scale x, scale y, offset x, offset y): light-space x, y -> atlas u, v
    texel: float  # world units per texel


@dataclass
class ShadowFit:
    """The cascades and what they share: one light-space matrix (camera-relative world ->
    light x, y in world units and the stored depth), and the depth range in world units."""

    cascades: list
    light_view: np.ndarray  # (4, 4)
    depth_range: float


def light_basis(direction) -> np.ndarray:
    """(3, 3) rows x, y, z of light space: z against the light's travel (towards the light)."""
    d = np.asarray(direction, np.float64)
    z = -d / max(np.linalg.norm(d), 1e-300)
    up = np.array([0.0, 1.0, 0.0]) if abs(z[1]) < 0.99 else np.array([1.0, 0.0, 0.0])
    x = np.cross(up, z)
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z])


def auto_cascades(scene) -> int:
    """How many cascades a scene's default view calls for, by its far / near depth ratio: one up
    to 50 (a model seen from outside), then one more per factor of 10, at most MAX_CASCADES."""
    lo, hi = scene.bounds()
    if not np.all(np.isfinite(lo)) or not np.all(np.isfinite(hi)):
        return 1
    cam = scene.default_camera(16 / 9)
    eye = np.asarray(cam.position, np.float64)
    forward = np.asarray(cam.target, np.float64) - eye
    forward /= max(np.linalg.norm(forward), 1e-300)
    corners = box_corners(lo, hi) - eye
    depth = corners @ forward
    near = max(float(depth.min()), float(cam.near))
    far = min(float(depth.max()), float(cam.far))
    ratio = far / max(near, 1e-30) if far > near else 1.0
    return int(np.clip(1 + np.ceil(np.log10(max(ratio / 50.0, 1.0))), 1, MAX_CASCADES))


def depth_extent(camera, lo, hi) -> tuple[float, float]:
    """The view depths that the box [lo, hi] (camera-relative) covers, within near and far."""
    corners = box_corners(lo, hi)
    depth = corners @ camera.forward
    near = max(float(depth.min()), camera.near)
    far = min(float(depth.max()), camera.far)
    if not far > near:
        near, far = camera.near, max(camera.near * 2.0, min(camera.far, camera.near * 1e4))
    return near, far


def split_depths(near: float, far: float, count: int, blend: float = SPLIT_BLEND) -> np.ndarray:
    i = np.arange(1, count + 1) / count
    log = near * (far / near) ** i
    uniform = near + (far - near) * i
    return blend * log + (1.0 - blend) * uniform


def slice_corners(camera, near: float, far: float) -> np.ndarray:
    """(8, 3) camera-relative world corners of the view between two view depths."""
    p00, p11, cx, cy = camera.proj_params
    out = []
    for d in (near, far):
        s = 1.0 if camera.orthographic else d
        for nx in (-1.0, 1.0):
            for ny in (-1.0, 1.0):
                out.append([(nx + cx) / p00 * s, (ny + cy) / p11 * s, -d])
    return np.asarray(out) @ camera.view_rot  # view -> world


def fit_cascades(camera, direction, bounds, count: int, map_size: int, reversed_z: bool) -> ShadowFit:
    """Cascades for a frame camera (viewer.render.camera.FrameCamera), the light's travel
    direction and the world bounds of the casters (lo, hi); cascade i occupies atlas column i.
    Every cascade shares the light's rotation and depth range: only its square differs."""
    basis = light_basis(direction)
    box_lo, box_hi = _light_box(basis, bounds, camera.position)
    box_radius = 0.5 * float(np.max(box_hi[:2] - box_lo[:2])) * 1.02
    lo = np.asarray(bounds[0], np.float64) - camera.position
    hi = np.asarray(bounds[1], np.float64) - camera.position
    near, far = depth_extent(camera, lo, hi)
    squares = []
    start = near
    for end in split_depths(near, far, count):
        pts = slice_corners(camera, start, end) @ basis.T
        centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
        radius = float(np.max(np.linalg.norm(pts - centre, axis=1)))
        if box_radius < radius:  # the scene is smaller than the slice: frame the scene
            radius, centre = box_radius, 0.5 * (box_lo + box_hi)
        squares.append(_square(float(end), centre, radius, map_size))
        start = end
    return _light_space(basis, box_lo, box_hi, squares, reversed_z)


def fit_scene(direction, bounds, map_size: int, reversed_z: bool, camera_position, anchor) -> ShadowFit:
    """One cascade over the casters' whole bounds, whatever the view: its map depends only on the
    light and the casters, so it can be drawn once and kept while they stay still. The square is
    fitted and snapped about `anchor` (a world point that does not move with the camera, e.g. the
    bounds' centre), then the matrices are made camera-relative: the same map for every camera."""
    basis = light_basis(direction)
    box_lo, box_hi = _light_box(basis, bounds, anchor)
    radius = 0.5 * float(np.max(box_hi[:2] - box_lo[:2])) * 1.02
    fit = _light_space(basis, box_lo, box_hi, [_square(np.inf, 0.5 * (box_lo + box_hi), radius, map_size)], reversed_z)
    shift = np.eye(4)  # camera-relative -> anchor-relative
    shift[:3, 3] = np.asarray(camera_position, np.float64) - np.asarray(anchor, np.float64)
    c = fit.cascades[0]
    fit.cascades[0] = Cascade(c.far, c.clip @ shift, c.cull @ shift, c.uv, c.texel)
    fit.light_view = fit.light_view @ shift
    return fit


def _light_box(basis, bounds, origin) -> tuple[np.ndarray, np.ndarray]:
    """The casters' bounds, relative to `origin`, as a box in light space."""
    lo = np.asarray(bounds[0], np.float64) - origin
    hi = np.asarray(bounds[1], np.float64) - origin
    corners = box_corners(lo, hi)
    box_light = corners @ basis.T
    return box_light.min(axis=0), box_light.max(axis=0)


def _square(end: float, centre, radius: float, map_size: int) -> tuple:
    """A cascade's square in light space, its centre snapped to whole texels (no shimmer)."""
    radius = max(radius, 1e-30)
    texel = 2.0 * radius / map_size
    return end, (np.floor(centre[:2] / texel) + 0.5) * texel, radius, texel


def _light_space(basis, box_lo, box_hi, squares, reversed_z: bool) -> ShadowFit:
    """The matrices of the cascades' squares, sharing the light's rotation and depth range."""
    count = len(squares)
    margin = max(sq[3] for sq in squares)  # a texel of the coarsest cascade each side
    z_near = float(box_hi[2]) + margin  # towards the light
    depth_range = max(z_near - (float(box_lo[2]) - margin), 1e-30)
    # Light space: x, y in world units; t = (z_near - z) / range in [0, 1], 0 at the light.
    view = np.eye(4)
    view[:3, :3] = basis
    t_row = np.array([0.0, 0.0, -1.0 / depth_range, z_near / depth_range])
    stored = (np.array([0, 0, 0, 1.0]) - t_row) if reversed_z else t_row  # the depth the rasteriser stores
    light_view = np.eye(4)
    light_view[2] = stored
    light_view = light_view @ view
    cascades = []
    for i, (end, (cx, cy), radius, texel) in enumerate(squares):
        ortho = np.eye(4)
        ortho[0] = [1.0 / radius, 0, 0, -cx / radius]
        ortho[1] = [0, 1.0 / radius, 0, -cy / radius]
        gl = ortho.copy()
        gl[2] = 2.0 * t_row - np.array([0, 0, 0, 1.0])  # z_ndc = 2t - 1, GL's convention
        clip = ortho.copy()
        clip[2] = (np.array([0, 0, 0, 1.0]) - t_row) if reversed_z else gl[2]  # clip control [0, 1]: near at 1
        # NDC x = (x - cx) / r -> u = (ndc * 0.5 + 0.5 + i) / count; v = ndc y * 0.5 + 0.5.
        uv = (0.5 / radius / count, 0.5 / radius, (0.5 - 0.5 * cx / radius + i) / count, 0.5 - 0.5 * cy / radius)
        cascades.append(Cascade(end, clip @ view, gl @ view, uv, texel))
    return ShadowFit(cascades, light_view, depth_range)
