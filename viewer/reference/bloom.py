"""The bloom chain in float64 on the CPU, written from its description (shaders/bloom.frag):
soft-knee bright pass plus emission, Karis-weighted 13-tap first downsample, 13-tap
downsamples, 3x3 tent upsamples that add each level to the one above, and the average over the
levels added to the image (on the GPU by the tone map, as it reads the image). Bilinear taps, clamped to the edge inside the image and zero
outside it, as the GPU samples them. Images are (H, W, 3), row 0 at the top."""

from __future__ import annotations

import numpy as np


def _bilinear(img: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Sample img at texture coordinates (u right, v up from the bottom row), zero outside [0, 1]."""
    h, w = img.shape[:2]
    gl = img[::-1]  # row 0 at the bottom, as a GL texture
    x = u * w - 0.5
    y = v * h - 0.5
    x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
    fx, fy = (x - x0)[..., None], (y - y0)[..., None]

    def at(yy, xx):
        return gl[np.clip(yy, 0, h - 1), np.clip(xx, 0, w - 1)]

    out = (at(y0, x0) * (1 - fx) * (1 - fy) + at(y0, x0 + 1) * fx * (1 - fy)
           + at(y0 + 1, x0) * (1 - fx) * fy + at(y0 + 1, x0 + 1) * fx * fy)
    inside = (u >= 0) & (u <= 1) & (v >= 0) & (v <= 1)
    return np.where(inside[..., None], out, 0.0)


def _grid(w: int, h: int):
    v, u = np.meshgrid((np.arange(h) + 0.5) / h, (np.arange(w) + 0.5) / w, indexing="ij")
    return u, v  # GL order: row 0 = bottom


def _luma(c):
    return c @ np.array([0.2126, 0.7152, 0.0722])


def _downsample(sample, src_size, dst_size, karis: bool) -> np.ndarray:
    u, v = _grid(*dst_size)
    tx, ty = 1.0 / src_size[0], 1.0 / src_size[1]
    t = lambda dx, dy: sample(u + dx * tx, v + dy * ty)
    a, b, c = t(-2, 2), t(0, 2), t(2, 2)
    d, e, f = t(-2, 0), t(0, 0), t(2, 0)
    g, hh, i = t(-2, -2), t(0, -2), t(2, -2)
    j, k, l, m = t(-1, 1), t(1, 1), t(-1, -1), t(1, -1)
    boxes = [(j + k + l + m) / 4, (a + b + d + e) / 4, (b + c + e + f) / 4, (d + e + g + hh) / 4, (e + f + hh + i) / 4]
    weights = [0.5, 0.125, 0.125, 0.125, 0.125]
    if not karis:
        return sum(wt * bx for wt, bx in zip(weights, boxes))
    ws = [wt / (1 + _luma(bx))[..., None] for wt, bx in zip(weights, boxes)]
    return sum(w_ * bx for w_, bx in zip(ws, boxes)) / np.maximum(sum(ws), 1e-30)


def _tent(img_gl: np.ndarray, dst_size) -> np.ndarray:
    src_h, src_w = img_gl.shape[:2]
    u, v = _grid(*dst_size)
    tx, ty = 1.0 / src_w, 1.0 / src_h
    s = lambda dx, dy: _bilinear(img_gl[::-1], u + dx * tx, v + dy * ty)
    return (4 * s(0, 0) + 2 * (s(-1, 0) + s(1, 0) + s(0, -1) + s(0, 1)) + s(-1, -1) + s(1, -1) + s(-1, 1) + s(1, 1)) / 16


def bloom_reference(hdr: np.ndarray, emissive: np.ndarray, settings, exposure: float = 1.0) -> np.ndarray:
    """What the bloom chain adds to `hdr` (row 0 at the top, float64). As on the GPU, the bright
    pass is evaluated at each tap of the first downsample, on filtered samples."""
    h, w = hdr.shape[:2]
    return bloom_added(bloom_top_level(hdr, emissive, settings, exposure), (w, h), settings, exposure)


def bloom_top_level(hdr: np.ndarray, emissive: np.ndarray, settings, exposure: float = 1.0) -> np.ndarray:
    """The chain's top level (the GPU's `bloom_0`) once every level below is added back, row 0
    at the top: what the tone map brings to the image."""
    h, w = hdr.shape[:2]
    hdr = np.clip(hdr, 0, 65504) * exposure
    emissive = np.clip(emissive, 0, 65504) * exposure

    def bright(uu, vv):
        """The bright pass where a tap falls: on bilinear samples of the image and of emission."""
        inside = (uu >= 0) & (uu <= 1) & (vv >= 0) & (vv <= 1)
        e = _bilinear(emissive, uu, vv)
        c = np.maximum(_bilinear(hdr, uu, vv) - e, 0.0)
        b = c.max(axis=-1)
        soft = np.clip(b - settings.threshold + settings.knee, 0, 2 * settings.knee)
        soft = soft * soft / (4 * settings.knee + 1e-5)
        out = c * (np.maximum(soft, b - settings.threshold) / np.maximum(b, 1e-5))[..., None] + e
        return np.where(inside[..., None], out, 0.0)

    sizes = [(max(1, int(round(w * 0.5 ** (k + 1)))), max(1, int(round(h * 0.5 ** (k + 1))))) for k in range(settings.levels)]
    levels = [_downsample(bright, (w, h), sizes[0], True)]  # GL row order
    for k in range(1, settings.levels):
        prev = levels[-1]
        levels.append(_downsample(lambda uu, vv, p=prev: _bilinear(p[::-1], uu, vv), sizes[k - 1], sizes[k], False))
    for k in range(settings.levels - 2, -1, -1):
        levels[k] = levels[k] + _tent(levels[k + 1], sizes[k])
    return levels[0][::-1]


def bloom_added(top: np.ndarray, size, settings, exposure: float = 1.0) -> np.ndarray:
    """The glow that the top level `top` (row 0 at the top) adds to an image of `size` (w, h):
    the last tent upsample, times intensity / (levels x exposure)."""
    return _tent(top[::-1], size)[::-1] * (settings.intensity / (settings.levels * exposure))
