"""Errors that reach the user as one line and exit code 2.

Everything the user can get wrong (a path, a file's contents, a --set value, a size)
raises a subclass of ViewerError with a message that names the file or the key.
The CLI prints it and exits 2; nothing else is printed, so there is no traceback.
"""

from __future__ import annotations


class ViewerError(Exception):
    """A problem with the user's input, reported as one line."""

    exit_code = 2

    def __init__(self, message: str, path: str | None = None):
        self.path = path
        super().__init__(f"{path}: {message}" if path else message)


class SceneError(ViewerError):
    """A scene file that is missing, unreadable, corrupt or unsupported."""


class SettingsError(ViewerError):
    """A bad settings key, value or settings file."""


class GLSetupError(ViewerError):
    """No usable OpenGL context, or a shader that does not compile."""


WARNINGS_SHOWN = 20  # a file with thousands of broken objects must not bury the output


def warning_lines(name: str, warnings: list[str], limit: int = WARNINGS_SHOWN) -> list[str]:
    """What `viewer render`, `plan` and the window print of a scene's warnings: the first `limit`,
    then how many more there are (`viewer info` lists them all)."""
    lines = [f"viewer: warning: {name}: {w}" for w in warnings[:limit]]
    if len(warnings) > limit:
        lines.append(f"viewer: warning: {name}: {len(warnings) - limit} more warnings (`viewer info` lists them all)")
    return lines
