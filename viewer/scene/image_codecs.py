"""Encoded texture images to RGBA8 pixels: PNG, JPEG, WebP (EXT_texture_webp) and AVIF
(EXT_texture_avif) through Pillow, KTX2 with Basis Universal data (KHR_texture_basisu, ETC1S or
UASTC) through opengl_basisu.

KTX2 is transcoded to RGBA8 once at load: llvmpipe samples no GPU block format faster than
RGBA8, and the rest of the texture path (mipmaps, anisotropy) stays one path. opengl_basisu is
Binomial's basis_universal transcoder, unmodified (MIT and Apache-2.0); it is imported only when
a file has a KTX2 image. Every image's header is read before its pixels are: a size beyond
MAX_TEXTURE_SIDE or MAX_TEXTURE_PIXELS is refused before anything is allocated.
"""

from __future__ import annotations

import io
import warnings as py_warnings

import numpy as np
from PIL import Image

MAX_TEXTURE_SIDE = 16384
MAX_TEXTURE_PIXELS = 1 << 26  # 64 Mpx: 256 MiB as RGBA8, before mipmaps
KTX2_MAGIC = b"\xabKTX 20\xbb\r\n\x1a\n"


class ImageProblem(Exception):
    """Why some bytes are not a usable image (a sentence that follows "image N ...")."""


def _check_size(w: int, h: int) -> None:
    if w < 1 or h < 1:
        raise ImageProblem("has no pixels")
    if max(w, h) > MAX_TEXTURE_SIDE or w * h > MAX_TEXTURE_PIXELS:
        raise ImageProblem(f"is {w}x{h}, beyond the {MAX_TEXTURE_SIDE} px side / {MAX_TEXTURE_PIXELS} px limit")


def decode_image(data: bytes | None) -> np.ndarray:
    """(H, W, 4) uint8, row 0 at the top; ImageProblem where the bytes are not a usable image."""
    if data is None:
        raise ImageProblem("is missing")
    if data[:12] == KTX2_MAGIC:
        return _ktx2(data)
    limit = Image.MAX_IMAGE_PIXELS
    try:
        with py_warnings.catch_warnings():
            py_warnings.simplefilter("ignore")
            Image.MAX_IMAGE_PIXELS = None  # PIL's own bomb check would refuse before saying the size; ours below
            with Image.open(io.BytesIO(data)) as im:
                _check_size(*im.size)
                im.load()
                return np.ascontiguousarray(np.asarray(im.convert("RGBA"), dtype=np.uint8))
    except ImageProblem:
        raise
    except Exception as exc:  # PIL raises many kinds for corrupt data
        raise ImageProblem(f"is not a readable image ({exc.__class__.__name__})") from None
    finally:
        Image.MAX_IMAGE_PIXELS = limit


def _ktx2(data: bytes) -> np.ndarray:
    try:
        import opengl_basisu
    except ImportError:  # pragma: no cover - a dependency; only a broken install lacks it
        raise ImageProblem("is KTX2 and opengl_basisu is not installed") from None
    try:
        texture = opengl_basisu.open(bytes(data))
        _check_size(int(texture.width), int(texture.height))
        image = texture.transcode(opengl_basisu.Target.RGBA8, level=0)
    except ImageProblem:
        raise
    except Exception as exc:  # BasisuError (a ValueError) for corrupt or non-Basis KTX2
        raise ImageProblem(f"is not a KTX2 image the Basis Universal transcoder reads ({exc})") from None
    pixels = np.asarray(image.data, dtype=np.uint8).reshape(int(image.height), int(image.width), 4)
    return np.ascontiguousarray(pixels)


def image_format(data: bytes | None) -> str:
    """What codec the bytes are, by their signature (for `viewer info`'s decode times)."""
    data = data or b""
    if data[:12] == KTX2_MAGIC:
        return "ktx2"
    if data[:4] == b"RIFF" and data[8:12] == b"WEBP":
        return "webp"
    if data[4:8] == b"ftyp" and data[8:12] in (b"avif", b"avis"):
        return "avif"
    if data[:8] == b"\x89PNG\r\n\x1a\n":
        return "png"
    if data[:3] == b"\xff\xd8\xff":
        return "jpeg"
    return "other images"


def image_problem(data: bytes | None) -> str | None:
    """Why `data` is not a usable image, or None when it is."""
    try:
        decode_image(data)
    except ImageProblem as exc:
        return str(exc)
    return None
