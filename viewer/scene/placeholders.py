"""Missing or unreadable textures: the scene loads with a placeholder in their place, and a warning.

A placeholder fits the slot it stands in for: a magenta and grey checker for base colour (so that
the hole is visible), a flat normal for normal maps, white for metal-rough and occlusion, black
for emission. Images are checked before anything decodes them fully: their header must give a
size within MAX_TEXTURE_SIDE and MAX_TEXTURE_PIXELS, and the codec must verify their data.
"""

from __future__ import annotations

import io
import warnings as py_warnings

from PIL import Image

MAX_TEXTURE_SIDE = 16384
MAX_TEXTURE_PIXELS = 1 << 26  # 64 Mpx: 256 MiB as RGBA8, before mipmaps
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tga", ".gif", ".webp", ".ktx2")


def _png(pixels) -> bytes:
    buf = io.BytesIO()
    pixels.save(buf, "PNG")
    return buf.getvalue()


def _checker() -> bytes:
    im = Image.new("RGBA", (8, 8), (128, 128, 128, 255))
    for y in range(8):
        for x in range(8):
            if (x // 2 + y // 2) % 2 == 0:
                im.putpixel((x, y), (255, 0, 255, 255))
    return _png(im)


PLACEHOLDERS = {
    "baseColor": _checker(),
    "normal": _png(Image.new("RGBA", (1, 1), (128, 128, 255, 255))),
    "metallicRoughness": _png(Image.new("RGBA", (1, 1), (255, 255, 255, 255))),
    "occlusion": _png(Image.new("RGBA", (1, 1), (255, 255, 255, 255))),
    "emissive": _png(Image.new("RGBA", (1, 1), (0, 0, 0, 255))),
}


def image_problem(data: bytes | None) -> str | None:
    """Why `data` is not a usable image, or None when it is."""
    if data is None:
        return "is missing"
    limit = Image.MAX_IMAGE_PIXELS
    try:
        with py_warnings.catch_warnings():
            py_warnings.simplefilter("ignore")
            Image.MAX_IMAGE_PIXELS = None  # PIL's own bomb check would refuse before saying the size; ours below
            with Image.open(io.BytesIO(data)) as im:
                w, h = im.size
                if max(w, h) > MAX_TEXTURE_SIDE or w * h > MAX_TEXTURE_PIXELS:
                    return f"is {w}x{h}, beyond the {MAX_TEXTURE_SIDE} px side / {MAX_TEXTURE_PIXELS} px limit"
                if w < 1 or h < 1:
                    return "has no pixels"
                im.verify()
    except Exception as exc:  # PIL raises many kinds for corrupt data
        return f"is not a readable image ({exc.__class__.__name__})"
    finally:
        Image.MAX_IMAGE_PIXELS = limit
    return None
