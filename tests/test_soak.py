"""A short soak (viewer bench soak runs 10,000 frames): toggling views, effects and sizes while the
lights animate leaves no GL object behind and memory flat."""

from __future__ import annotations

import pytest

from viewer.bench import soak
from viewer.render.renderer import Renderer

SMALL = [(96, 54), (64, 36), (81, 47)]


@pytest.fixture
def small_sizes(monkeypatch):
    monkeypatch.setattr(soak, "SIZES", SMALL)


def test_short_soak_has_no_drift(small_sizes):
    result = soak.run("demo:spheres?lights=64", frames=300, toggle_every=10, resize_every=50, log=None)
    assert result["gl_drift"] == {}, result["gl_drift"]
    assert result["rss_drift"] < soak.RSS_DRIFT_LIMIT, result["rss_drift"]
    assert len({s["frame"] for s in result["samples"]}) >= 30


def test_soak_sees_a_leak(small_sizes, monkeypatch):
    """The check can fail: a renderer that keeps one buffer per frame is caught."""
    kept = []
    original = Renderer.render

    def leaky(self, *args, **kw):
        kept.append(self.ctx.buffer(reserve=16))
        return original(self, *args, **kw)

    monkeypatch.setattr(Renderer, "render", leaky)
    result = soak.run("demo:spheres?lights=64", frames=30, toggle_every=10, resize_every=50, log=None)
    assert result["gl_drift"].get("buffer", 0) >= 30 and not result["ok"]
