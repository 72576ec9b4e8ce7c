"""The shape of the code (../shared/DESIGN.md): one direction of imports, and rooms that a new
pass moves into without touching anything else."""

from __future__ import annotations

import ast
import io
import re
from contextlib import redirect_stdout
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from conftest import REPO, PanelDriver, scene
from viewer.render.graph.fullscreen import DepthMask, FullscreenPass, draw_fullscreen
from viewer.render.graph.framegraph import Pass, Stage
from viewer.render.graph.registry import register_pass, unregister_pass
from viewer.render.settings import Settings, option, remove_settings_group, settings_group, walk
from viewer.render.graph.targets import TargetDesc
from viewer.render.graph.views import View, view_names

VIEWER = REPO / "viewer"


# ---- the import graph -------------------------------------------------------------------------


def _modules() -> dict[str, Path]:
    out = {}
    for path in VIEWER.rglob("*.py"):
        rel = path.relative_to(REPO).with_suffix("")
        parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
        out[".".join(parts)] = path
    return out


def import_graph() -> dict[str, set[str]]:
    """module -> the viewer modules it imports, at the top or inside functions alike."""
    modules = _modules()
    graph = {}
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
        found = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                found |= {a.name for a in node.names}
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    parts = package.split(".")[: len(package.split(".")) - node.level + 1]
                    base = ".".join(parts + ([base] if base else []))
                for a in node.names:  # `from pkg import module` imports the module
                    found.add(f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base)
        graph[name] = {m for m in found if m in modules and m != name}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_import_graph_has_no_cycles():
    assert cycles(import_graph()) == []


def test_the_cycle_finder_finds_a_cycle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def _imports_of(prefixes) -> dict[str, set[str]]:
    return {m: deps for m, deps in import_graph().items() if any(m == p or m.startswith(p + ".") for p in prefixes)}


def test_layers_import_only_downwards():
    """app/, the CLI and the benches ask the plan and the views, never a pass module; the scene
    layer knows nothing of rendering; the oracles nothing of the renderer."""
    def offenders(prefixes, forbidden):
        return {m: sorted(d for d in deps if any(d == f or d.startswith(f + ".") for f in forbidden))
                for m, deps in _imports_of(prefixes).items()
                if any(d == f or d.startswith(f + ".") for f in forbidden for d in deps)}

    assert offenders(["viewer.app", "viewer.cli", "viewer.bench"], ["viewer.render.passes"]) == {}
    assert offenders(["viewer.scene"], ["viewer.render", "viewer.app", "viewer.bench", "viewer.reference", "viewer.cli"]) == {}
    assert offenders(["viewer.reference"], ["viewer.render", "viewer.app", "viewer.bench", "viewer.cli"]) == {}
    assert offenders(["viewer.render"], ["viewer.app", "viewer.bench", "viewer.cli", "viewer.reference"]) == {}


# ---- the rooms of viewer/render ----------------------------------------------------------------

# viewer/render holds its entry point, the settings tree and the tables a feature extends; the rest
# lives in rooms, each named by what it is. A material feature, end to end: its data in
# viewer/scene/material_features.py, its channels in gbuffer.py's table, its shading in one GLSL
# file under shaders/common/, its float64 reference in viewer/reference/material_brdf.py.
RENDER_TOP = {"__init__", "renderer", "settings", "camera", "gbuffer", "blend_order", "legend"}
ROOMS = {
    "graph": "the frame graph: passes, plan, targets, views, the frame's traits and timing",
    "gpu": "GL resources: context, shader library, samplers, the scene's buffers and textures",
    "lighting": "what lighting reads: light records, environment tables, shadow fitting, AO parameters",
    "passes": "one module per pass",
}
# room -> rooms it must not import (passes may use every room; nothing below imports a pass)
ROOM_MUST_NOT_IMPORT = {"gpu": {"graph", "lighting", "passes"}, "lighting": {"graph", "passes"}, "graph": {"passes"}}


def test_viewer_render_is_its_entry_point_its_tables_and_rooms():
    render = VIEWER / "render"
    top = {p.stem for p in render.glob("*.py")}
    assert top == RENDER_TOP, f"a module belongs in a room ({', '.join(ROOMS)}): {sorted(top - RENDER_TOP)}"
    rooms = {p.name for p in render.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    assert rooms == set(ROOMS)
    assert all(len(list((render / r).glob("*.py"))) > 2 for r in ROOMS)


def test_rooms_import_only_downwards():
    def room(module):
        parts = module.split(".")
        return parts[2] if len(parts) > 3 and parts[:2] == ["viewer", "render"] and parts[2] in ROOMS else None

    offenders = sorted(f"{m} -> {d}" for m, deps in import_graph().items() for d in deps
                       if room(m) in ROOM_MUST_NOT_IMPORT and room(d) in ROOM_MUST_NOT_IMPORT[room(m)])
    assert offenders == []


# ---- a new full-screen effect, in a few lines, with no other file touched -----------------------


@settings_group("tint")
@dataclass
class TintSettings:
    enabled: bool = option(True, "multiply the finished image by a colour (a test effect)")
    color: tuple = option((1.0, 0.5, 0.25), "the colour it multiplies by")


class TintPass(FullscreenPass):
    name = "tint"
    summary = "the finished image times a colour"
    order = Stage.LDR_EFFECTS + 50  # after antialiasing
    views = (View("tinted", "the tinted image", "tinted"),)
    shader = "test_tint.frag"
    output = "tinted"
    source = """#version 430 core
uniform sampler2D u_image;
uniform vec3 u_tint;
out vec4 out_color;
void main() { out_color = vec4(texelFetch(u_image, ivec2(gl_FragCoord.xy), 0).rgb * u_tint, 1.0); }
"""

    def targets(self, settings, traits):
        return {"tinted": TargetDesc(4, "f1")}

    def io(self, settings):
        return ("@final",), ("tinted",)

    def publish(self, settings):
        return {"final": "tinted"}

    def disabled(self, settings):
        return None if settings.tint.enabled else "tint.enabled = false"

    def inputs(self, frame):
        return {"u_image": frame.alias("final")}

    def uniforms(self, frame):
        return {"u_tint": tuple(frame.settings.tint.color)}


remove_settings_group("tint")  # registered only while the test below runs


@pytest.fixture
def tint():
    settings_group("tint")(TintSettings)
    register_pass(TintPass)
    yield
    unregister_pass(TintPass)
    remove_settings_group("tint")


def test_a_new_effect_shows_in_plan_settings_views_and_panel(gl, make_renderer, tint):
    from viewer.cli import main

    sc = scene("demo:cornell")
    s = Settings()
    assert "tint.enabled" in {leaf.key for leaf in walk(s)} and "tinted" in view_names()
    # The plan: it runs after AA, reads AA's image, and the frame ends in its target.
    r = make_renderer((96, 54))
    frame = r.render(sc, None, s)
    step = frame.plan.step("tint")
    assert step.runs and step.reads == ("ldr_aa",) and frame.plan.output == "tinted"
    out = io.StringIO()
    with redirect_stdout(out):
        assert main(["plan", "demo:cornell", "--size", "96x54"]) == 0
    assert re.search(r"^tint +yes ", out.getvalue(), re.M)
    # The picture is the untinted one times the colour.
    tinted = frame.image().astype(float)
    s.tint.enabled = False
    plain = r.render(sc, None, s)
    assert plain.plan.step("tint").reason == "disabled" and plain.plan.output == "ldr_aa"
    expected = plain.image().astype(float) * np.array([1.0, 0.5, 0.25])
    assert np.abs(tinted - expected).max() <= 1.0
    # Its view shows its target.
    s.render.view = "tinted"
    s.tint.enabled = True
    assert np.array_equal(r.render(sc, None, s).image(), tinted.astype(np.uint8))
    # The panel has its group and its widgets: open the group, click the checkbox.
    d = PanelDriver(gl, make_renderer((64, 64)), sc)
    try:
        d.click("group.tint")
        assert "tint.enabled" in d.panel.rects
        d.click("tint.enabled")
        assert d.settings.tint.enabled is False
    finally:
        d.close()


# ---- the full-screen helper's depth-tested mask ------------------------------------------------


class SkyMaskPass(Pass):
    """Paints the lit image where the G-buffer depth holds the clear value (the sky), through a
    depth test: the triangle at the far end of the range passes only where nothing is nearer."""

    name = "sky_paint"
    order = Stage.LIGHTING + 90
    source = """#version 430 core
out vec4 out_color;
void main() { out_color = vec4(1.0, 0.0, 1.0, 1.0); }
"""

    def io(self, settings):
        return ("hdr", "depth"), ("hdr",)

    def execute(self, frame):
        frame.shaders.register("test_sky.frag", self.source)
        far = frame.camera.depth_clear  # the value the G-buffer clears depth to
        draw_fullscreen(frame, "test_sky.frag", outputs=("hdr",), mask=DepthMask("depth", "==", far))


def test_a_depth_mask_shades_only_the_pixels_that_pass(make_renderer):
    sc = scene("demo:spheres")
    s = Settings()
    s.bloom.enabled = False
    s.aa.mode = "none"
    for depth in ("reversed", "standard"):
        s.gbuffer.depth = depth
        base = make_renderer((96, 54)).render(sc, None, s)
        sky = base.target("vdepth") <= 0
        reference = base.target("hdr")[..., :3].copy()
        register_pass(SkyMaskPass)
        try:
            hdr = make_renderer((96, 54)).render(sc, None, s).target("hdr")[..., :3]
        finally:
            unregister_pass(SkyMaskPass)
        assert sky.any() and (~sky).any()
        assert np.array_equal(hdr[~sky], reference[~sky]), "pixels with geometry must keep their colour"
        assert np.all(hdr[sky] == [1.0, 0.0, 1.0]), f"{depth}: every sky pixel is painted"


# ---- persistent targets ---------------------------------------------------------------------------


class BakePass(Pass):
    """Writes a fixed-size persistent target from a setting; counts how often it really runs."""

    name = "bake"
    order = Stage.GEOMETRY - 10
    runs = 0

    def targets(self, settings, traits):
        return {"baked": TargetDesc(1, "f4", fixed=(8, 4), persistent=True)}

    def io(self, settings):
        return (), ("baked",)

    def content_key(self, frame):
        return ("exposure", frame.settings.render.exposure)

    def execute(self, frame):
        BakePass.runs += 1
        frame.pool.texture("baked").write(np.full((4, 8), frame.settings.render.exposure, np.float32).tobytes())


class BakeReaderPass(Pass):
    name = "bake_reader"
    order = Stage.LIGHTING + 91

    def io(self, settings):
        return ("baked", "hdr"), ("hdr",)

    def execute(self, frame):
        pass


def test_a_persistent_target_is_kept_across_frames_and_resizes_until_its_key_changes(make_renderer):
    sc = scene("demo:cornell")
    s = Settings()
    for cls in (BakePass, BakeReaderPass):
        register_pass(cls)
    try:
        BakePass.runs = 0
        r = make_renderer((64, 36))
        first = r.render(sc, None, s)
        assert BakePass.runs == 1 and first.plan.targets["baked"].size_for((64, 36)) == (8, 4)
        assert "bake" in r.render(sc, None, s).stats["kept"] and BakePass.runs == 1
        texture = r.pool.texture("baked")
        r.resize((80, 40))
        frame = r.render(sc, None, s)
        assert BakePass.runs == 1 and r.pool.texture("baked") is texture  # a fixed size outlives a resize
        assert np.all(frame.target("baked") == 1.0)
        s.render.exposure = 2.0
        frame = r.render(sc, None, s)
        assert BakePass.runs == 2 and np.all(frame.target("baked") == 2.0)
    finally:
        for cls in (BakePass, BakeReaderPass):
            unregister_pass(cls)


def test_target_sizes_follow_what_they_say():
    render, output = (100, 60), (200, 120)
    assert TargetDesc(4, "f1").size_for(render, output) == (100, 60)
    assert TargetDesc(4, "f1", scale=0.5).size_for(render, output) == (50, 30)
    assert TargetDesc(4, "f1", relative_to="output").size_for(render, output) == (200, 120)
    assert TargetDesc(1, "f4", tile=16).size_for(render, output) == (7, 4)
    assert TargetDesc(1, "f4", fixed=(512, 512)).size_for(render, output) == (512, 512)
    # a mip chain and layers in the memory count: 4x4 + 2x2 + 1x1 texels, 6 layers, 8 bytes each
    assert TargetDesc(4, "f2", fixed=(4, 4), mips=3, layers=6).bytes_at(render, output) == (16 + 4 + 1) * 6 * 8


def test_layered_and_mipmapped_targets_allocate(gl):
    from viewer.render.graph.targets import TargetPool

    pool = TargetPool(gl)
    pool.resize((32, 16))
    pool.realize({"cube": TargetDesc(4, "f2", fixed=(16, 16), layers=6), "chain": TargetDesc(4, "f2", mips=4)})
    try:
        assert pool.texture("cube").size == (16, 16, 6)
        assert pool.texture("chain").size == (32, 16)
    finally:
        pool.release_all()
    assert gl.error == "GL_NO_ERROR"


# ---- render size and output size -----------------------------------------------------------------


def test_render_size_apart_from_output_size(make_renderer):
    """At half the output size the present pass upsamples the view bilinearly; at equal sizes it
    does not run and the picture is the view's target, bit for bit."""
    sc = scene("demo:cornell")
    s = Settings()
    same = make_renderer((96, 54)).render(sc, None, s)
    assert same.plan.step("present").reason == "not needed" and same.plan.output == "ldr_aa"
    low = make_renderer((48, 27)).render(sc, None, s).image().astype(float)
    r = make_renderer((96, 54))
    r.resize((96, 54), render_size=(48, 27))
    frame = r.render(sc, None, s)
    assert frame.plan.step("present").runs and frame.plan.output == "output"
    assert frame.size == (48, 27) and frame.image().shape == (54, 96, 3)
    # Bilinear resampling with clamped edges, written independently in numpy.
    ys = np.clip((np.arange(54) + 0.5) * 27 / 54 - 0.5, 0, 26)
    xs = np.clip((np.arange(96) + 0.5) * 48 / 96 - 0.5, 0, 47)
    y0, x0 = np.floor(ys).astype(int), np.floor(xs).astype(int)
    y1, x1 = np.minimum(y0 + 1, 26), np.minimum(x0 + 1, 47)
    fy, fx = (ys - y0)[:, None, None], (xs - x0)[None, :, None]
    top = low[y0][:, x0] * (1 - fx) + low[y0][:, x1] * fx
    bottom = low[y1][:, x0] * (1 - fx) + low[y1][:, x1] * fx
    expected = top * (1 - fy) + bottom * fy
    assert np.abs(frame.image() - expected).max() <= 1.0


# ---- timing only when asked ------------------------------------------------------------------------


def test_passes_are_fenced_only_when_profiling(make_renderer):
    sc = scene("demo:cornell")
    s = Settings()
    r = make_renderer((64, 36))
    assert r.render(sc, None, s).timings == {}  # profile.fence is off by default
    s.profile.fence = True
    timed = r.render(sc, None, s)
    assert set(timed.timings) == {step.name for step in timed.plan.running} and timed.total_ms > 0
    assert r.plans_made == 1  # profiling changes no pass: the plan stays
