"""The floor of any history kept at the output size (`bench filters`' orbit rows).

Temporal AA keeps one colour per output pixel and resamples it every frame along the velocity.
How well can that go while the view moves? Take the best history there is, the supersampled image
of an earlier pose, and reproject it to the current pose the way the resolve does (each pixel
along the velocity of the nearest surface around it, read with Catmull-Rom in linear light), one
frame at a time: its edge error against the current pose's supersampled image is what the history
brings to the resolve before the current frame adds anything. On the CPU in float64, independent
of the shader; the velocity and depth come from the renderer's own targets.
"""

from __future__ import annotations

import numpy as np

from viewer.reference.tonemap import srgb_decode, srgb_encode


def catmull_rom(t: np.ndarray) -> np.ndarray:
    """The Catmull-Rom kernel's weight at distance t (texels)."""
    t = np.abs(t)
    return np.where(t < 1, (1.5 * t - 2.5) * t * t + 1, np.where(t < 2, ((-0.5 * t + 2.5) * t - 4) * t + 2, 0.0))


def resample(image: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """image (rows top-down, channels last) at the points (x, y) in pixels (centres at +0.5),
    with the separable 4 x 4 Catmull-Rom kernel, the edge texels repeated beyond the border."""
    h, w = image.shape[:2]
    fx, fy = x - 0.5, y - 0.5
    x0, y0 = np.floor(fx).astype(int), np.floor(fy).astype(int)
    out = np.zeros(image.shape, np.float64)
    total = np.zeros(image.shape[:2], np.float64)
    for j in range(-1, 3):
        wy = catmull_rom(fy - (y0 + j))
        rows = np.clip(y0 + j, 0, h - 1)
        for i in range(-1, 3):
            wgt = catmull_rom(fx - (x0 + i)) * wy
            out += image[rows, np.clip(x0 + i, 0, w - 1)] * wgt[..., None]
            total += wgt
    return out / total[..., None]


def nearest_surface_velocity(velocity: np.ndarray, depth: np.ndarray) -> np.ndarray:
    """Each pixel's velocity taken from the nearest surface of its 3 x 3 neighbourhood (depth 0:
    background, the farthest), as temporal AA moves an edge with the object in front. (The resolve
    looks at the 2 x 2 around its jittered point; the 3 x 3 holds every jitter's 2 x 2.)"""
    z = np.where(depth > 0, depth, np.inf)
    best = np.full(z.shape, np.inf)
    out = velocity[..., :2].copy()
    h, w = z.shape
    pad_z = np.pad(z, 1, mode="edge")
    pad_v = np.pad(velocity[..., :2], ((1, 1), (1, 1), (0, 0)), mode="edge")
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            zs = pad_z[1 + dy:1 + dy + h, 1 + dx:1 + dx + w]
            nearer = zs < best
            best = np.where(nearer, zs, best)
            out = np.where(nearer[..., None], pad_v[1 + dy:1 + dy + h, 1 + dx:1 + dx + w], out)
    return out


def holds(previous_depth: np.ndarray, depth: np.ndarray, x: np.ndarray, y: np.ndarray, tolerance: float) -> np.ndarray:
    """Where the previous frame's view depths of the 2 x 2 texels around (x, y) (pixels) hold this
    frame's depth within `tolerance` (relative): a surface seen in both frames, not disoccluded.
    Depth 0 is the background, farther than anything."""
    h, w = depth.shape
    far = lambda z: np.where(z > 0, z, np.inf)
    x0, y0 = np.floor(x - 0.5).astype(int), np.floor(y - 0.5).astype(int)
    taps = [far(previous_depth[np.clip(y0 + j, 0, h - 1), np.clip(x0 + i, 0, w - 1)]) for j in (0, 1) for i in (0, 1)]
    lo, hi, now = np.minimum.reduce(taps), np.maximum.reduce(taps), far(depth)
    with np.errstate(invalid="ignore"):  # inf * (1 - tolerance) is inf: the background matches the background
        return (now * (1 - tolerance) <= hi) & (now * (1 + tolerance) >= lo)


def reproject(display_image: np.ndarray, velocity: np.ndarray, depth: np.ndarray, previous_depth: np.ndarray,
              tolerance: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """A display image of the previous pose brought to this one: velocity in pixels since the
    previous frame (x right, y up, as the velocity target holds it), depth this frame's view depth,
    previous_depth the previous frame's. Also where the history holds: the point was on screen
    and is no disocclusion (temporal AA rejects the history elsewhere)."""
    v = nearest_surface_velocity(velocity.astype(np.float64), depth.astype(np.float64))
    h, w = depth.shape
    y, x = np.mgrid[0:h, 0:w].astype(np.float64) + 0.5
    sx, sy = x - v[..., 0], y + v[..., 1]
    moved = resample(srgb_decode(display_image.astype(np.float64)), sx, sy)
    valid = (sx >= 0) & (sx <= w) & (sy >= 0) & (sy <= h) & holds(previous_depth, depth, sx, sy, tolerance)
    return srgb_encode(np.clip(moved, 0.0, 1.0)), valid
