"""The numerically hard cases (viewer/bench/stability.py holds the list, the bench prints it):
every target of every pass stays finite, and the error against each case's reference stays
within its stated bound."""

from __future__ import annotations

import math

import numpy as np
import pytest

from viewer.bench import stability, stability_checks, stability_scenes
from viewer.scene.demos import load_demo
from viewer.cli import main


@pytest.fixture(scope="module")
def session(gl):
    s = stability_checks.Session(gl)
    yield s
    s.release()


@pytest.mark.parametrize("case", stability.CASES, ids=[c.name for c in stability.CASES])
def test_hard_case_is_finite_and_bounded(session, case):
    result = stability.run_case(session, case)
    assert not result.nonfinite, f"non-finite values in {result.nonfinite}"
    assert result.error <= case.bound, f"{case.metric}: {result.error} > {case.bound} ({result.note})"


def test_reversed_z_keeps_what_24_bit_depth_loses(session):
    """The gain of the depth scheme: at near 1e-4 and far 1e5, 24-bit standard depth loses the
    quads beyond a few thousand units; reversed-Z float depth keeps every one."""
    d24 = stability.run_case(session, stability.BY_NAME["near_far_1e9_d24"])
    rz = stability.run_case(session, stability.BY_NAME["near_far_1e9"])
    assert d24.error > 0.2 and "50000: 100%" in d24.note
    assert rz.error == 0.0


def test_nonfinite_check_can_fail(session):
    """The finiteness check reads the real targets back: a NaN planted in one is found."""
    sc = load_demo("demo:cornell")
    frame = session.render(sc, stability_scenes.framed(sc), stability_checks.everything(), shutter=0.02)
    assert stability_checks.nonfinite_in(frame) == []
    tex = session._renderers[stability_checks.SIZE].pool.texture("ao_blurred")
    tex.write(np.full(tex.size[::-1], np.nan, np.float16).tobytes())
    assert stability_checks.nonfinite_in(frame) == ["ao_blurred"]


def test_info_reports_repairs(tmp_path, capsys):
    path = stability_scenes.degenerate_gltf(tmp_path / "degenerate.gltf")
    assert main(["info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "zero-area triangles dropped: 2" in out and "zero-length or NaN normals replaced: 2" in out


def test_stability_bench_prints_every_case(tmp_path, capsys):
    out = tmp_path / "stability.json"
    assert main(["bench", "stability", "size_1x1", "hdr_bright", "--json", str(out)]) == 0
    import json

    rows = json.loads(out.read_text())["rows"]
    assert [r["case"] for r in rows] == ["size_1x1", "hdr_bright"] and all(r["ok"] == "yes" for r in rows)
    assert math.isfinite(rows[1]["error"])
