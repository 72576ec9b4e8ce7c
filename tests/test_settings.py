"""The typed settings tree: parsing, validation, JSON round trip, and the walk the panel uses."""

from __future__ import annotations

import json

import pytest

from viewer.errors import SettingsError
from viewer.render.settings import Settings, apply_override, get_value, walk


def test_override_parses_by_type():
    s = Settings()
    apply_override(s, "render.exposure=2.5")
    apply_override(s, "lighting.ambient=off")
    apply_override(s, "render.background=0.1,0.2,0.3")
    apply_override(s, "lighting.technique=forward")
    assert s.render.exposure == 2.5 and s.lighting.ambient is False
    assert s.render.background == (0.1, 0.2, 0.3) and get_value(s, "lighting.technique") == "forward"


@pytest.mark.parametrize("text", ["render.exposure=nan", "render.exposure=0", "render.tonemap=filmic", "lighting.ambient=maybe",
                                  "render.background=1,2", "x=1", "render=1", "render.exposure.extra=1"])
def test_bad_overrides_are_refused(text):
    with pytest.raises(SettingsError):
        apply_override(Settings(), text)


def test_json_round_trip(tmp_path):
    s = Settings()
    apply_override(s, "render.view=normal")
    apply_override(s, "debug.heat_max=32")
    path = tmp_path / "s.json"
    s.save(path)
    t = Settings.load(path)
    assert t.to_dict() == s.to_dict()
    data = json.loads(path.read_text())
    data["render"]["exposure"] = True  # a bool is not a number here
    path.write_text(json.dumps(data))
    with pytest.raises(SettingsError, match="render.exposure"):
        Settings.load(path)


def test_walk_lists_every_leaf_with_metadata():
    leaves = list(walk(Settings()))
    keys = [l.key for l in leaves]
    assert "render.view" in keys and "lighting.technique" in keys and len(keys) == len(set(keys))
    for leaf in leaves:
        assert leaf.help
        if leaf.type in (int, float) and leaf.key != "render.background":
            assert leaf.min is not None and leaf.max is not None
