"""Environments: distant light as an equirectangular image of linear radiance.

Convention (the CPU references and shaders/common/environment.glsl share it): image row 0 is the
top (+Y, up); u = 0.5 looks along -Z; for a direction d, u = atan2(d.x, -d.z) / 2 pi + 0.5 and
v = acos(d.y) / pi, v = 0 being row 0.

Three kinds:
- "studio", made here by code: a neutral grey room lit by a few white softboxes, in the spirit
  of three.js's RoomEnvironment, so that every file is lit with no download;
- "uniform": the scene's ambient colour in every direction (the built-in demos are designed so);
- a Radiance `.hdr` or OpenEXR `.exr` file, read with OpenCV.
Non-finite and negative texels are repaired (to 0) and counted, so that no NaN reaches a buffer.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from viewer.errors import SettingsError

MAX_ENV_TEXELS = 8192 * 4096  # a larger panorama is refused rather than read for seconds
ENV_SUFFIXES = (".hdr", ".exr")
MAX_TEXTURE_WIDTH = 4096  # wider panoramas are box-averaged on upload


@dataclass(eq=False)
class Environment:
    name: str  # "studio", "uniform" or the file's path
    pixels: np.ndarray  # (H, W, 3) float32 linear radiance, row 0 = up
    key: tuple  # what identifies the contents (prefiltered results are kept per key)
    uniform: bool = False  # the same radiance everywhere: no texture is needed to shade with it
    repairs: list = field(default_factory=list)

    @property
    def size(self) -> tuple[int, int]:
        return int(self.pixels.shape[1]), int(self.pixels.shape[0])

    @property
    def texture_size(self) -> tuple[int, int]:
        """The size the GPU holds it at: halved while wider than MAX_TEXTURE_WIDTH."""
        w, h = self.size
        while w > MAX_TEXTURE_WIDTH and w % 2 == 0 and h % 2 == 0:
            w, h = w // 2, h // 2
        return w, h

    def texture_pixels(self) -> np.ndarray:
        """(h, w, 3) float32 at texture_size, box-averaged (the integral is kept)."""
        p = self.pixels
        while p.shape[1] > self.texture_size[0]:
            p = p.reshape(p.shape[0] // 2, 2, p.shape[1] // 2, 2, 3).mean(axis=(1, 3), dtype=np.float64)
        return np.ascontiguousarray(p, dtype=np.float32)

    @property
    def max_radiance(self) -> float:
        return float(self.pixels.max()) if self.pixels.size else 0.0


# ---- directions <-> equirectangular coordinates ------------------------------------------------
def texel_directions(width: int, height: int) -> np.ndarray:
    """(H, W, 3) unit directions through texel centres, float64."""
    u = (np.arange(width) + 0.5) / width
    v = (np.arange(height) + 0.5) / height
    phi = (u - 0.5) * 2.0 * np.pi
    theta = v * np.pi
    st, ct = np.sin(theta)[:, None], np.cos(theta)[:, None]
    return np.stack(np.broadcast_arrays(st * np.sin(phi)[None, :], ct, -st * np.cos(phi)[None, :]), axis=-1)


def octahedral_directions(width: int, height: int) -> np.ndarray:
    """(H, W, 3) unit directions through the texel centres of an octahedral environment map
    (shaders/common/octahedral.glsl: +Y at the centre), row 0 = v 0 as GL stores it."""
    u = (np.arange(width) + 0.5) / width * 2.0 - 1.0
    v = (np.arange(height) + 0.5) / height * 2.0 - 1.0
    fx, fy = np.meshgrid(u, v)
    n = np.stack([fx, fy, 1.0 - np.abs(fx) - np.abs(fy)], axis=-1)
    t = np.clip(-n[..., 2], 0.0, 1.0)
    n[..., 0] += np.where(n[..., 0] >= 0.0, -t, t)
    n[..., 1] += np.where(n[..., 1] >= 0.0, -t, t)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    return n[..., [0, 2, 1]]  # octahedral (x, z, y) -> world (x, y, z)


def texel_solid_angles(width: int, height: int) -> np.ndarray:
    """(H, 1) solid angle of each texel of a row (the same along a row), float64; they sum to 4 pi."""
    edges = np.linspace(0.0, np.pi, height + 1)
    return ((np.cos(edges[:-1]) - np.cos(edges[1:])) * (2.0 * np.pi / width))[:, None]


def direction_to_uv(d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    d = np.asarray(d, dtype=np.float64)
    u = np.arctan2(d[..., 0], -d[..., 2]) / (2.0 * np.pi) + 0.5
    v = np.arccos(np.clip(d[..., 1], -1.0, 1.0)) / np.pi
    return u, v


def solid_angle_mips(pixels: np.ndarray) -> list[np.ndarray]:
    """The mip chain of an equirectangular image, each texel the solid-angle-weighted mean of the
    four below it (a plain 2 x 2 mean would let the many small texels near the poles count as
    much as the few large ones at the horizon). Levels halve (rounding down, at least 1) to 1 x 1."""
    level = np.asarray(pixels, dtype=np.float64)
    weight = np.broadcast_to(texel_solid_angles(level.shape[1], level.shape[0]), level.shape[:2]).copy()
    out = [np.ascontiguousarray(level, dtype=np.float32)]
    while level.shape[0] > 1 or level.shape[1] > 1:
        h, w = level.shape[:2]
        nh, nw = max(h // 2, 1), max(w // 2, 1)
        fy, fx = h // nh, w // nw
        lw = level[: nh * fy, : nw * fx] * weight[: nh * fy, : nw * fx, None]
        sums = lw.reshape(nh, fy, nw, fx, 3).sum(axis=(1, 3))
        weights = weight[: nh * fy, : nw * fx].reshape(nh, fy, nw, fx).sum(axis=(1, 3))
        level = sums / np.maximum(weights, 1e-300)[..., None]
        weight = weights
        out.append(np.ascontiguousarray(level, dtype=np.float32))
    return out


def rotation_y(degrees: float) -> np.ndarray:
    """World -> environment: an environment rotated by +degrees about +Y is looked up with this."""
    a = np.radians(float(degrees))
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])


def sample_bilinear(pixels: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Radiance along directions d (..., 3), bilinear, wrapping in u: the CPU references' lookup."""
    h, w = pixels.shape[:2]
    u, v = direction_to_uv(d)
    x = u * w - 0.5
    y = np.clip(v * h - 0.5, 0.0, h - 1.0)
    x0 = np.floor(x).astype(np.int64)
    y0 = np.floor(y).astype(np.int64)
    fx, fy = (x - x0)[..., None], (y - y0)[..., None]
    x0m, x1m = x0 % w, (x0 + 1) % w
    y1 = np.minimum(y0 + 1, h - 1)
    p = pixels.astype(np.float64, copy=False)
    top = p[y0, x0m] * (1 - fx) + p[y0, x1m] * fx
    bottom = p[y1, x0m] * (1 - fx) + p[y1, x1m] * fx
    return top * (1 - fy) + bottom * fy


# ---- the built-in studio -----------------------------------------------------------------------
# Softboxes: (azimuth deg, elevation deg, half width deg, half height deg, radiance). Azimuth 0
# is -Z (where the default camera looks from +Z is behind it), 90 is +X.
STUDIO_BOXES = (
    (35.0, 40.0, 16.0, 10.0, 12.0),   # key, front right, high
    (-60.0, 25.0, 12.0, 14.0, 4.0),   # fill, left
    (160.0, 30.0, 18.0, 8.0, 5.0),    # rim, behind
    (0.0, 82.0, 40.0, 5.0, 6.0),      # overhead strip
)


SOFT_EDGE = 8.0  # degrees over which a softbox's edge falls off


def _smoothstep(t):
    return t * t * (3.0 - 2.0 * t)


@lru_cache(maxsize=2)
def _studio_pixels(width: int) -> np.ndarray:
    height = width // 2
    ss = 2  # supersampled
    d = texel_directions(width * ss, height * ss)
    y = d[..., 1]
    # A grey room: darker floor, lighter ceiling, a soft band at the horizon.
    base = np.where(y < 0.0, 0.25 + 0.1 * (1.0 + y), 0.45 + 0.35 * y)
    azimuth = np.degrees(np.arctan2(d[..., 0], -d[..., 2]))
    elevation = np.degrees(np.arcsin(np.clip(y, -1.0, 1.0)))
    radiance = base.copy()
    for az, el, hw, hh, value in STUDIO_BOXES:
        da = (azimuth - az + 180.0) % 360.0 - 180.0
        # A diffuser's edge: the radiance falls off over SOFT_EDGE degrees (smoothstep).
        across = np.clip((hw - np.abs(da) * np.cos(np.radians(elevation))) / SOFT_EDGE + 0.5, 0.0, 1.0)
        along = np.clip((hh - np.abs(elevation - el)) / SOFT_EDGE + 0.5, 0.0, 1.0)
        weight = _smoothstep(across) * _smoothstep(along)
        radiance = radiance + (value - radiance) * weight
    radiance = radiance.reshape(height, ss, width, ss).mean(axis=(1, 3))
    rgb = np.repeat(radiance[..., None], 3, axis=-1).astype(np.float32)
    rgb.setflags(write=False)
    return rgb


def studio(width: int = 512) -> Environment:
    return Environment("studio", _studio_pixels(int(width)), ("studio", int(width)))


def uniform(color) -> Environment:
    c = np.clip(np.nan_to_num(np.asarray(color, dtype=np.float64), nan=0.0, posinf=0.0), 0.0, 1e30)
    pixels = np.broadcast_to(c.astype(np.float32), (1, 1, 3)).copy()
    return Environment("uniform", pixels, ("uniform", tuple(float(x) for x in c)), uniform=True)


# ---- files -------------------------------------------------------------------------------------
def load_file(path: str | os.PathLike) -> Environment:
    """An equirectangular .hdr or .exr, as float32 RGB; a one-line SettingsError if it cannot be used."""
    p = Path(path).expanduser()
    where = str(path)
    if p.suffix.lower() not in ENV_SUFFIXES:
        raise SettingsError(f"an environment must be a .hdr or .exr file, not '{p.suffix or p.name}'", where)
    if not p.is_file():
        raise SettingsError("no such environment file", where)
    stat = p.stat()
    return _load_cached(str(p.resolve()), stat.st_mtime_ns, stat.st_size, where)


@lru_cache(maxsize=4)
def _load_cached(resolved: str, mtime: int, size: int, where: str) -> Environment:
    os.environ.setdefault("OPENCV_IO_ENABLE_OPENEXR", "1")  # OpenCV reads EXR only when asked before import
    import cv2

    try:
        image = cv2.imread(resolved, cv2.IMREAD_ANYDEPTH | cv2.IMREAD_ANYCOLOR | cv2.IMREAD_UNCHANGED)
    except cv2.error:
        image = None
    if image is None or image.size == 0:
        raise SettingsError("not a readable Radiance HDR or OpenEXR image", where)
    if image.shape[0] * image.shape[1] > MAX_ENV_TEXELS:
        raise SettingsError(f"is {image.shape[1]}x{image.shape[0]}, more texels than the {MAX_ENV_TEXELS} an "
                            "environment may have", where)
    image = image.astype(np.float32)
    if image.ndim == 2:
        image = np.repeat(image[..., None], 3, axis=-1)
    channels = image.shape[2]
    image = image[..., :3][..., ::-1] if channels >= 3 else np.repeat(image[..., :1], 3, axis=-1)  # BGR -> RGB
    image = np.ascontiguousarray(image)
    repairs = []
    bad = ~np.isfinite(image) | (image < 0.0)
    if bad.any():
        repairs.append(f"{int(bad.any(axis=-1).sum())} texels not finite or negative, set to 0")
        image = np.where(bad, 0.0, image).astype(np.float32)
    image = np.minimum(image, np.float32(3.0e38))
    image.setflags(write=False)
    return Environment(where, image, ("file", resolved, mtime, size), repairs=repairs)


def write_file(path, rgb) -> str:
    """Write (H, W, 3) linear RGB as a .hdr or .exr that load_file reads back (tests, benches)."""
    os.environ.setdefault("OPENCV_IO_ENABLE_OPENEXR", "1")
    import cv2

    cv2.imwrite(str(path), np.ascontiguousarray(np.asarray(rgb, np.float32)[..., ::-1]))  # RGB -> OpenCV's BGR
    return str(path)


def resolve(name: str, scene) -> Environment:
    """The environment a setting names: "auto" is the scene's own (studio for files, the ambient
    colour for the demos), "studio", "uniform", or a path."""
    if name == "auto":
        name = getattr(scene, "environment", "uniform")
    if name == "uniform":
        return uniform(np.asarray(scene.ambient_color, dtype=np.float64) * float(scene.ambient_intensity))
    if name == "studio":
        return studio()
    return load_file(name)


def frame_environment(scene, settings) -> Environment:
    """The environment that lights a frame of `scene` with `settings` (lighting.environment)."""
    return resolve(settings.lighting.environment, scene)
