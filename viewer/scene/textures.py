"""Seeded procedural textures for the built-in scenes (numpy only, deterministic)."""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from viewer.scene.model import Texture


def value_noise(size: int, octaves: int = 4, seed: int = 0) -> np.ndarray:
    """Tileable fractal value noise in [0, 1], shape (size, size)."""
    rng = np.random.default_rng(seed)
    out = np.zeros((size, size))
    amp, total = 1.0, 0.0
    for o in range(octaves):
        cells = 4 * 2**o
        grid = rng.random((cells, cells))
        # Bicubic upsampling with wrap-around keeps the texture tileable.
        up = ndimage.zoom(np.tile(grid, (3, 3)), size / cells, order=3, mode="grid-wrap", grid_mode=True)
        out += amp * up[size : 2 * size, size : 2 * size]
        total += amp
        amp *= 0.5
    out /= total
    lo, hi = out.min(), out.max()
    return (out - lo) / max(hi - lo, 1e-9)


def _srgb_u8(rgb_linear: np.ndarray) -> np.ndarray:
    c = np.clip(rgb_linear, 0.0, 1.0)
    s = np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1 / 2.4) - 0.055)
    return np.round(s * 255.0).astype(np.uint8)


def _rgba(name: str, rgb: np.ndarray, encode_srgb: bool) -> Texture:
    u8 = _srgb_u8(rgb) if encode_srgb else np.round(np.clip(rgb, 0, 1) * 255).astype(np.uint8)
    alpha = np.full(u8.shape[:2] + (1,), 255, np.uint8)
    return Texture(name, np.ascontiguousarray(np.concatenate([u8, alpha], axis=2)))


def tinted(name: str, noise: np.ndarray, dark, light) -> Texture:
    dark, light = np.asarray(dark, float), np.asarray(light, float)
    return _rgba(name, dark + (light - dark) * noise[..., None], True)


def floor_tiles(size: int = 512, tiles: int = 4, seed: int = 1):
    """Two-tone stone tiles with grout: (albedo sRGB, normal map, height) for one texture tile."""
    y, x = np.mgrid[0:size, 0:size] / size * tiles
    cell = (np.floor(x) + np.floor(y)) % 2
    fx, fy = x % 1.0, y % 1.0
    grout = np.minimum(np.minimum(fx, 1 - fx), np.minimum(fy, 1 - fy))
    height = np.clip(grout / 0.03, 0.0, 1.0)  # 0 in the grout, 1 on the tile
    noise = value_noise(size, 5, seed)
    a = np.array([0.62, 0.56, 0.47])
    b = np.array([0.33, 0.30, 0.27])
    base = np.where(cell[..., None] > 0, a, b) * (0.85 + 0.3 * noise[..., None])
    base = base * (0.55 + 0.45 * height[..., None])
    albedo = _rgba("floor_tiles", base, True)
    return albedo, normal_map("floor_tiles_normal", height, strength=6.0), height


def normal_map(name: str, height: np.ndarray, strength: float = 1.0) -> Texture:
    """Tangent-space normal map (OpenGL convention, +Y up in the image) from a height field.
    Image row 0 is the top, where v is largest, hence the sign of dv."""
    dx = (np.roll(height, -1, axis=1) - np.roll(height, 1, axis=1)) * 0.5
    dv = -(np.roll(height, -1, axis=0) - np.roll(height, 1, axis=0)) * 0.5
    n = np.stack([-dx * strength, -dv * strength, np.ones_like(height)], axis=-1)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    return _rgba(name, n * 0.5 + 0.5, False)


def wood(size: int = 256, seed: int = 3) -> Texture:
    y, x = np.mgrid[0:size, 0:size] / size
    noise = value_noise(size, 4, seed)
    rings = 0.5 + 0.5 * np.sin((x * 14 + noise * 3.0) * 2 * np.pi)
    planks = (np.floor(y * 4) % 2) * 0.08
    c = np.array([0.20, 0.11, 0.05]) + np.array([0.22, 0.13, 0.06]) * rings[..., None]
    return _rgba("wood", c * (0.92 + planks)[..., None], True)


def fabric(size: int, color, seed: int = 4) -> Texture:
    y, x = np.mgrid[0:size, 0:size]
    weave = 0.85 + 0.15 * ((x // 2 + y // 2) % 2)
    noise = value_noise(size, 3, seed)
    stripe = np.where((x // (size // 8)) % 4 == 0, 0.55, 1.0)
    c = np.asarray(color, float) * (weave * (0.9 + 0.2 * noise) * stripe)[..., None]
    return _rgba("fabric", c, True)
