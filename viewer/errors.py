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
