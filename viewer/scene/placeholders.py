"""Missing or unreadable textures: the scene loads with a placeholder in their place, and a warning.

A placeholder fits the slot it stands in for: a magenta and grey checker for base colour (so that
the hole is visible), a flat normal for normal maps, white for metal-rough and occlusion, black
for emission. What makes an image unusable is decided by viewer/scene/image_codecs.py.
"""

from __future__ import annotations

import io

from PIL import Image

from viewer.scene.image_codecs import image_problem  # noqa: F401  (the OBJ resolver asks here)

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tga", ".gif", ".webp", ".avif", ".ktx2")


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
    "anisotropy": _png(Image.new("RGBA", (1, 1), (255, 128, 255, 255))),  # along the tangent, full strength
}
