"""`viewer render`, `info` and `plan` end to end, and the --gbuffer-out contract."""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image

from viewer.cli import main
from viewer.render.graph.views import view_names


def test_render_every_view(tmp_path, capsys):
    for view in view_names():
        out = tmp_path / f"{view}.png"
        assert main(["render", "demo:cornell", "-o", str(out), "--size", "64x48", "--view", view]) == 0
        img = np.asarray(Image.open(out))
        assert img.shape == (48, 64, 3)
    capsys.readouterr()


def test_render_stats_report_ms_and_memory(tmp_path, capsys):
    assert main(["render", "demo:cornell", "-o", str(tmp_path / "a.png"), "--size", "80x60", "--stats",
                 "--stats-frames", "2"]) == 0
    out = capsys.readouterr().out
    assert "finish()-fenced" in out and "median of 2 frames after the first" in out
    for name in ("gbuffer", "screen_lighting", "light_volumes", "tonemap"):
        assert f"  {name}" in out and " ms" in out
    assert "B/px" in out and "MiB" in out
    # 28 bytes per pixel at 80x60.
    assert "28 B/px" in out


def test_gbuffer_out_contract(tmp_path, capsys):
    d = tmp_path / "gb"
    assert main(["render", "demo:cornell", "-o", str(tmp_path / "a.png"), "--size", "64x48", "--gbuffer-out", str(d),
                 "--look-from", "0.3,1.2,3.5", "--look-at", "0,1,0", "--fov", "40"]) == 0
    cam = json.loads((d / "camera.json").read_text())
    assert set(cam) == {"width", "height", "view", "projection", "type", "near", "far"} and cam["type"] == "perspective"
    assert (cam["width"], cam["height"]) == (64, 48)
    view, proj = np.array(cam["view"]), np.array(cam["projection"])
    assert view.shape == proj.shape == (4, 4)
    pos = np.load(d / "position.npy")
    nrm = np.load(d / "normal.npy")
    depth = np.load(d / "depth.npy")
    albedo = np.load(d / "albedo.npy")
    assert pos.dtype == nrm.dtype == depth.dtype == albedo.dtype == np.float32
    assert pos.shape == (48, 64, 3) and depth.shape == (48, 64)
    bg = ~np.isfinite(depth)
    assert np.isposinf(depth[bg]).all() and np.isnan(pos[bg]).all() and np.isnan(nrm[bg]).all()
    fg = ~bg
    assert fg.sum() > 1000
    assert np.allclose(np.linalg.norm(nrm[fg], axis=-1), 1.0, atol=1e-4)
    # The matrices reproduce depth and pixel positions: project the world positions.
    p = np.concatenate([pos[fg], np.ones((fg.sum(), 1))], axis=1).astype(np.float64)
    v = p @ view.T
    assert np.allclose(-v[:, 2], depth[fg], rtol=1e-4)
    clip = v @ proj.T
    ndc = clip[:, :2] / clip[:, 3:]
    ys, xs = np.nonzero(fg)
    px = (ndc[:, 0] + 1) / 2 * 64
    py = (1 - (ndc[:, 1] + 1) / 2) * 48  # row 0 = top
    assert np.allclose(px, xs + 0.5, atol=1e-3) and np.allclose(py, ys + 0.5, atol=1e-3)
    assert near_ok(cam)
    ao = np.load(d / "ao.npy")
    assert ao.dtype == np.float32 and ao.shape == (48, 64)
    assert np.isnan(ao[bg]).all() and (ao[fg] >= 0).all() and (ao[fg] <= 1).all()
    assert ao[fg].min() < 0.95  # the box's corners are occluded
    settings = json.loads((d / "settings.json").read_text())
    assert settings["render"]["view"] == "final"
    # Cornell's left wall is red in linear base colour.
    assert np.nanmax(albedo[..., 0]) > 0.6
    capsys.readouterr()


def near_ok(cam) -> bool:
    return 0 < cam["near"] < cam["far"]


def test_gbuffer_out_ao_follows_the_settings(tmp_path, capsys):
    d = tmp_path / "gb"
    assert main(["render", "demo:cornell", "-o", str(tmp_path / "a.png"), "--size", "64x48", "--gbuffer-out", str(d),
                 "--set", "ssao.enabled=false"]) == 0
    ao = np.load(d / "ao.npy")
    fg = np.isfinite(np.load(d / "depth.npy"))
    assert (ao[fg] == 1.0).all()
    capsys.readouterr()


def test_reference_views_render(tmp_path, capsys):
    for view in ("ao_reference", "ao_error"):
        out = tmp_path / f"{view}.png"
        assert main(["render", "demo:cornell", "-o", str(out), "--size", "48x32", "--view", view, "--ref-samples", "16"]) == 0
        img = np.asarray(Image.open(out)).astype(int)
        assert img.std() > 5
    capsys.readouterr()


def test_info_reports_content(capsys):
    assert main(["info", "demo:spheres"]) == 0
    out = capsys.readouterr().out
    assert "materials: 26" in out and "lights: 4" in out and "bounds:" in out


def test_plan_json(capsys):
    assert main(["plan", "demo:cornell", "--view", "albedo", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    runs = {p["name"] for p in data["passes"] if p["runs"]}
    assert runs == {"gbuffer", "debug_view"}
    assert data["total_bytes"] > 0
    for p in data["passes"]:
        assert set(p) >= {"name", "runs", "reason", "reads", "writes", "bytes"}
        assert (p["reason"] is None) == p["runs"]


@pytest.mark.parametrize("demo", ["demo:atrium", "demo:cornell", "demo:spheres"])
def test_plan_explains_every_pass_of_every_demo(capsys, demo):
    from viewer.render.graph.pipeline import standard_passes

    assert main(["plan", demo]) == 0
    out = capsys.readouterr().out
    rows = {line.split()[0]: line.split()[1] for line in out.splitlines()[2:] if line and not line.startswith(" ")
            and line.split()[0] in {p.name for p in standard_passes()}}
    assert set(rows) == {p.name for p in standard_passes()}
    for name, runs in rows.items():
        assert runs == "yes" or f"  {name}: " in out, f"{name} is skipped without a reason"
    assert "screen_lighting terms:" in out and "total" in out


def test_bench_plan_writes_rows(tmp_path, capsys):
    out = tmp_path / "plan.json"
    assert main(["bench", "plan", "demo:spheres?lights=1", "demo:cornell", "--size", "64x36", "--frames", "1",
                 "--json", str(out)]) == 0
    rows = json.loads(out.read_text())["rows"]
    assert [r["scene"] for r in rows] == ["demo:spheres?lights=1", "demo:cornell"]
    for r in rows:
        assert {"scene", "pruned_ms", "full_ms", "passes_skipped"} <= set(r)
        assert r["passes_skipped"] >= 3 and r["max_diff"] <= 1
    assert "| scene |" in capsys.readouterr().out


def test_bench_all_writes_one_report(tmp_path, monkeypatch, capsys):
    from viewer.bench import everything

    monkeypatch.setattr(everything, "BENCHES", [
        ("stability", "Hard cases", [], ["size_1x1", "hdr_dim"]),
        ("plan", "Plan", [], ["demo:cornell", "--size", "64x36", "--frames", "1"]),
    ])
    assert main(["bench", "all", "--quick", "--out", str(tmp_path)]) == 0
    report = (tmp_path / "report.md").read_text()
    assert "## Hard cases" in report and "| size_1x1 |" in report and "| hdr_dim |" in report
    assert "## Plan" in report and "| demo:cornell |" in report
    assert "Python" in report.splitlines()[2]  # the machine it ran on
    for name in ("stability", "plan"):
        assert (tmp_path / f"{name}.png").stat().st_size > 1000 and (tmp_path / f"{name}.json").exists()
        assert f"![{name}]({name}.png)" in report
