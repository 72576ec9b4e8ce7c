"""Settings that persist between runs of the window, in one JSON file.

The file is $VIEWER_SETTINGS if set, else $XDG_CONFIG_HOME/deferred-viewer/settings.json
(~/.config/... by default). A file that cannot be read gives defaults and a warning, never a
crash: a settings file from an older version must not lock the user out.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from viewer.errors import SettingsError
from viewer.render.settings import Settings


def default_path() -> Path:
    if os.environ.get("VIEWER_SETTINGS"):
        return Path(os.environ["VIEWER_SETTINGS"])
    base = Path(os.environ.get("XDG_CONFIG_HOME") or Path.home() / ".config")
    return base / "deferred-viewer" / "settings.json"


class SettingsStore:
    def __init__(self, path: Path | None = None):
        self.path = path or default_path()
        self._saved: str | None = None

    def load(self) -> Settings:
        if not self.path.exists():
            return Settings()
        try:
            s = Settings.load(self.path)
        except SettingsError as exc:
            print(f"viewer: warning: {exc}; using the default settings", file=sys.stderr)
            return Settings()
        self._saved = json.dumps(s.to_dict(), sort_keys=True)
        return s

    def save(self, settings: Settings) -> bool:
        """Write the file if the settings changed since the last save; True if written."""
        text = json.dumps(settings.to_dict(), sort_keys=True)
        if text == self._saved:
            return False
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            settings.save(self.path)
        except OSError as exc:
            print(f"viewer: warning: cannot save settings to {self.path} ({exc.strerror})", file=sys.stderr)
            return False
        self._saved = text
        return True
