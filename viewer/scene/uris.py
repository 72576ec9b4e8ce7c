"""Which URIs a scene file may name: files inside its own folder and data: URIs, nothing else.

The glTF validator, the glTF buffer reader and the loader's trimesh resolver (images, an OBJ's
mtllib) all ask here, so that one rule decides what may be opened."""

from __future__ import annotations

import re
from pathlib import Path

from viewer.errors import SceneError

_SCHEME = re.compile(r"^[a-zA-Z][a-zA-Z0-9+.-]*:")


def check_uri(uri: str, source) -> None:
    """Raise SceneError (naming `source`) for a URI that leaves the scene's folder or the disk."""
    text = uri.strip()
    if _SCHEME.match(text) and not text.startswith("data:"):
        raise SceneError(f"refuses the external URI '{text[:60]}' (only files in the scene's folder and data: URIs)", str(source))
    parts = Path(text.replace("\\", "/")).parts
    if text.startswith(("/", "\\")) or ".." in parts:
        raise SceneError(f"refuses the path '{text[:60]}' outside the scene's folder", str(source))
