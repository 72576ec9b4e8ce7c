"""References made with the renderer itself, for the filters: supersampling for antialiasing
and sub-frames averaged over the shutter for motion blur. Both are brute force (many pixels,
many frames) where the filters are one cheap pass."""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from viewer.reference.tonemap import display, srgb_decode, srgb_encode
from viewer.render.settings import without_filters


# A reference of a filter of the finished image keeps the passes that make the image (AO, glow)
# and drops the filters under study (AA, motion blur): see settings.without_filters.
BEFORE_AA = ("ssao", "bloom")


def box_downsample(image_u8: np.ndarray, fx: int, fy: int) -> np.ndarray:
    """Average fx x fy blocks of an sRGB image in linear light; float display values in [0, 1]."""
    lin = srgb_decode(image_u8.astype(np.float64) / 255.0)
    h, w = lin.shape[0] // fy, lin.shape[1] // fx
    lin = lin[: h * fy, : w * fx].reshape(h, fy, w, fx, -1).mean(axis=(1, 3))
    return srgb_encode(lin)


def supersampled(make_renderer, scene, camera, settings, size, fx: int = 2, fy: int = 2, time: float = 0.0) -> np.ndarray:
    """The image at `size` from a render at (fx * w, fy * h) pixels, box-filtered: display values."""
    w, h = size
    big = make_renderer((w * fx, h * fy)).render(scene, camera, without_filters(settings, keep=BEFORE_AA), time=time).image()
    return box_downsample(big, fx, fy)


def interpolate_camera(a, b, u: float):
    """The camera a fraction u of the way from a to b (positions and targets linearly)."""
    from dataclasses import replace

    lerp = lambda p, q: tuple((1 - u) * np.asarray(p, float) + u * np.asarray(q, float))
    return replace(b, position=lerp(a.position, b.position), target=lerp(a.target, b.target))


def shutter_average(renderer, scene, camera, settings, time: float, shutter: float, previous_camera=None,
                    subframes: int = 32) -> np.ndarray:
    """The frame at `time` with the shutter open over [time - shutter, time]: `subframes` frames
    spread evenly over it (camera interpolated too), averaged in linear HDR, then shown with the
    CPU display transform. Display values in [0, 1]."""
    s = without_filters(settings, keep=BEFORE_AA)
    s.bloom.enabled = False  # bloom would act on each sub-frame; compare the blur alone
    prev = previous_camera or camera
    acc = None
    for k in range(subframes):
        u = (k + 0.5) / subframes
        frame = renderer.render(scene, interpolate_camera(prev, camera, u), s, time=time - shutter * (1 - u))
        hdr = frame.target("hdr")[..., :3].astype(np.float64)
        acc = hdr if acc is None else acc + hdr
    return display(acc / subframes, s.render.exposure, s.render.tonemap)


def orbit_camera(camera, degrees: float):
    """The camera turned `degrees` about the vertical axis through its target (the window's orbit)."""
    from dataclasses import replace

    a = np.radians(degrees)
    c, s = np.cos(a), np.sin(a)
    offset = np.subtract(camera.position, camera.target)
    turned = (c * offset[0] + s * offset[2], offset[1], -s * offset[0] + c * offset[2])
    return replace(camera, position=tuple(np.add(camera.target, turned)))


def edge_mask(frame) -> np.ndarray:
    """Geometric edges of a frame, from its G-buffer (CPU, independent of the shader's mask)."""
    from viewer.render.gpu.export import gbuffer_arrays

    g = gbuffer_arrays(frame)
    d = g["depth"]
    inv = np.where(np.isfinite(d), 1.0 / np.maximum(d, 1e-30), 0.0)
    covered = inv > 0
    n = np.nan_to_num(g["normal"])
    edge = np.zeros(d.shape, bool)
    for axis in (0, 1):
        lap = np.abs(np.roll(inv, 1, axis) + np.roll(inv, -1, axis) - 2 * inv)
        edge |= covered & (lap > 0.05 * inv)
        edge |= np.roll(covered, 1, axis) != covered
        both = covered & np.roll(covered, 1, axis)
        edge |= both & (np.sum(n * np.roll(n, 1, axis), axis=-1) < 0.5)
    edge[0], edge[-1], edge[:, 0], edge[:, -1] = False, False, False, False
    return ndimage.binary_dilation(edge, iterations=1)
