"""Interior views for the AO bench (issue 16, part 1): demo:interior and the atrium's arcade, each
measured against ray-traced AO. The bench reports MAE, bias and the ratio to AO = 1 per view."""

from __future__ import annotations

import numpy as np

from conftest import scene
from viewer.bench import ao
from viewer.bench.views import ao_views


def test_interior_views_are_listed():
    atrium = dict((name, inside) for name, _, inside in ao_views(scene("demo:atrium"), 16 / 9))
    assert atrium == {"default": False, "arcade": True}
    interior = [name for name, _, inside in ao_views(scene("demo:interior"), 16 / 9) if inside]
    assert interior == ["hall", "door"]


def test_interior_demo_has_hidden_occluders(make_renderer):
    """The hall view sees columns behind columns and the ceiling: covered everywhere, no sky."""
    sc = scene("demo:interior")
    name, cam, _ = ao_views(sc, 16 / 9)[0]
    frame = make_renderer((96, 54)).render(sc, cam)
    assert name == "hall" and (frame.target("vdepth") > 0).all()


def test_bench_reports_each_interior_view(gl):
    rows = ao.run(["demo:interior"], size=(64, 36), methods=("gtao",), samples=(16,), blurs=(True,), frames=1,
                  ref_samples=16, log=lambda *_: None, baked=False)  # baked AO: tests/test_baked_ao.py
    assert [r["view"] for r in rows] == ["hall", "door"]
    for r in rows:
        assert r["interior"] and np.isfinite(r["mae"]) and np.isfinite(r["bias"])
        assert 0.0 < r["ratio"] < 1.0, r  # better than AO = 1, and worse than perfect
    assert "hall" in ao.interior_summary(rows)
