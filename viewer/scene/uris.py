"""Which URIs a scene file may name: files inside its own folder and data: URIs, nothing else.

The glTF document check, the glTF buffer and image readers and the loader's trimesh resolver
(images, an OBJ's mtllib) all ask here, so that one rule decides what may be opened. A URI is
judged as it is written and again after percent-decoding (`%2e%2e/` is `../`), and the file it
names must resolve, links followed, to a place inside the scene's folder."""

from __future__ import annotations

import re
from pathlib import Path
from urllib.parse import unquote

from viewer.errors import SceneError

_SCHEME = re.compile(r"^[a-zA-Z][a-zA-Z0-9+.-]*:")


def check_uri(uri: str, source) -> None:
    """Raise SceneError (naming `source`) for a URI that leaves the scene's folder or the disk."""
    if uri.startswith("data:"):
        return
    for text in (uri.strip(), unquote(uri).strip()):
        if "\x00" in text:
            raise SceneError(f"refuses the URI '{text[:60]!r}': it holds a NUL character", str(source))
        if _SCHEME.match(text) and not text.startswith("data:"):
            raise SceneError(f"refuses the external URI '{text[:60]}' (only files in the scene's folder and data: URIs)",
                             str(source))
        parts = Path(text.replace("\\", "/")).parts
        if text.startswith(("/", "\\")) or ".." in parts:
            raise SceneError(f"refuses the path '{text[:60]}' outside the scene's folder", str(source))


def file_in_folder(uri: str, source) -> Path:
    """The file a (checked) relative URI names beside `source`; SceneError where it would resolve
    outside the scene's folder (through a symbolic link, say)."""
    check_uri(uri, source)
    folder = Path(source).parent
    target = folder / unquote(uri)
    try:
        inside = target.resolve().is_relative_to(folder.resolve())
    except (OSError, RuntimeError, ValueError):  # a loop of links, an unreadable folder
        inside = False
    if not inside:
        raise SceneError(f"refuses the path '{uri[:60]}': it leads outside the scene's folder", str(source))
    return target
