"""`viewer bench frame`: what a frame costs, pass by pass, in units of this machine.

The machines are shared and their speed swings, so a millisecond means little from one run to
the next. Each run therefore times a calibration pass beside the frame: a full-screen pass that
reads 8 RGBA16F texels at 8 neighbouring pixels and writes RGBA8, at the same size. The frame's
cost in calibration units is comparable across runs and machines of one kind.

Rows: every pass of the default frame (fenced medians); the whole frame; the window's frame
interval while orbiting (p50, p95, from `viewer view --orbit-seconds --log`, where a display is
available), with the default settings and with every optional effect off (the window's floor);
the G-buffer pass against the number of instances of one mesh (demo:instances);
and the G-buffer pass of skinned meshes against the same triangles baked into the pose.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from viewer.bench.common import Rows, figure, markdown_table, plain_log_axis, progress, report, timed_frames

CALIBRATION = """#version 430 core
uniform sampler2D u_source;
out vec4 out_color;
void main() {
    ivec2 p = ivec2(gl_FragCoord.xy);
    ivec2 top = textureSize(u_source, 0) - 1;
    vec4 s = vec4(0.0);
    for (int i = 0; i < 8; ++i) s += texelFetch(u_source, clamp(p + ivec2(i - 4, (i * 3) % 5 - 2), ivec2(0), top), 0);
    out_color = s * 0.125;
}
"""
INSTANCE_COUNTS = (100, 1000, 10000, 20000, 100000)
COLUMNS = [("row", "row", ""), ("ms", "ms", ".2f"), ("units", "calibration units", ".2f"), ("note", "note", "")]


def calibration_ms(ctx, size, repeats: int = 9) -> float:
    """Median fenced ms of the calibration pass at `size`."""
    rng = np.random.default_rng(0)
    src = ctx.texture(size, 4, rng.random((size[1], size[0], 4)).astype(np.float16).tobytes(), dtype="f2")
    dst = ctx.texture(size, 4, dtype="f1")
    fbo = ctx.framebuffer([dst])
    prog = ctx.program(vertex_shader="#version 430 core\nvoid main() { vec2 p = vec2((gl_VertexID << 1) & 2, gl_VertexID & 2);"
                                     " gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0); }", fragment_shader=CALIBRATION)
    vao = ctx.vertex_array(prog, [])
    try:
        fbo.use()
        src.use(0)
        prog["u_source"].value = 0
        times = []
        for _ in range(repeats + 1):
            ctx.finish()
            t0 = time.perf_counter()
            vao.render(vertices=3)
            ctx.finish()
            times.append((time.perf_counter() - t0) * 1e3)
        return float(np.median(times[1:]))
    finally:
        ctx.detect_framebuffer(0).use()
        for obj in (vao, prog, fbo, dst, src):
            obj.release()


def frame_rows(scene_spec: str, size, frames: int, log=progress) -> tuple[list[dict], float]:
    from viewer.bench.common import renderer_session
    from viewer.render.settings import Settings
    from viewer.scene import load_scene

    scene = load_scene(scene_spec)
    with renderer_session(size) as r:
        timed = timed_frames(r, scene, None, Settings(), frames)
        unit = calibration_ms(r.ctx, size)
    log(f"{scene_spec} at {size[0]}x{size[1]}: calibration pass {unit:.2f} ms")
    rows = Rows()
    rows += [{"row": f"pass {name}", "ms": float(np.median([f.timings[name] for f in timed]))} for name in timed[0].timings]
    total = float(np.median([f.total_ms for f in timed]))
    rows.append({"row": "frame", "ms": total, "note": f"{scene_spec}, {size[0]}x{size[1]}, default settings"})
    rows.append({"row": "calibration", "ms": unit, "note": "8 RGBA16F texel fetches -> RGBA8, full screen"})
    for row in rows:
        row["units"] = row["ms"] / unit
        row.setdefault("note", "")
    return rows, unit


# The window's floor: the same orbit with every optional effect off (G-buffer, lighting, tone
# map and present remain), so that the default's interval reads against what no effect costs.
EFFECTS_OFF = ("ssao.enabled=false", "bloom.enabled=false", "aa.mode=none", "motion_blur.enabled=false",
               "shadows.enabled=false")


def window_rows(scene_spec: str, size, unit: float, seconds: float = 6.0, log=progress, overrides=(),
                label: str = "") -> list[dict]:
    """The window's frame interval while orbiting, from a scripted `viewer view` run with the
    settings `overrides` (KEY=VALUE); `label` goes after the row names."""
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return [{"row": f"window orbit p50{label}", "ms": float("nan"), "units": float("nan"),
                 "note": "no display: run under Xvfb (xvfb-run viewer bench frame) for the window rows"}]
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "log.json"
        env = dict(os.environ, VIEWER_SETTINGS=str(Path(tmp) / "settings.json"))
        frames = int(seconds * 40) + 60  # the orbit, then still frames (refined, then nothing to render)
        cmd = [sys.executable, "-m", "viewer", "view", scene_spec, "--size", f"{size[0]}x{size[1]}", "--frames", str(frames),
               "--orbit-seconds", str(seconds), "--log", str(path)]
        cmd += [arg for kv in overrides for arg in ("--set", kv)]
        log("window: " + " ".join(cmd[2:]))
        subprocess.run(cmd, check=True, capture_output=True, timeout=600, env=env)
        frames = json.loads(path.read_text())["frames"]
    moving = [f for f in frames if f["moving"]][5:]  # after the controller's first steps
    intervals = np.array([f["frame_ms"] for f in moving]) if moving else np.array([np.nan])
    stop = next((f["t"] for f in frames if not f["moving"]), float("nan"))
    full = next((f["t"] for f in frames if f["full_quality"]), float("nan"))
    scales = [f["scale"] for f in moving]
    note = f"orbit at 45 deg/s; render scale {min(scales, default=1):.2f}-{max(scales, default=1):.2f}"
    if overrides:
        note += "; " + ", ".join(overrides)
    return [{"row": f"window orbit p50{label}", "ms": float(np.percentile(intervals, 50)), "note": note},
            {"row": f"window orbit p95{label}", "ms": float(np.percentile(intervals, 95)), "note": note},
            {"row": f"window full quality after stop{label}", "ms": (full - stop) * 1e3, "note": "from the last moving frame"}]


def moving_picture_rows(scene_spec: str, size, scale: float = 0.25, still_frames: int = 16, log=progress) -> list[dict]:
    """The window's picture while turning (at `scale`, as the orbit's controller settles at the
    floor on software GL) against the still picture of the same pose (full size, refined over
    `still_frames`), headless: the MAE of the display values and the PSNR, for each
    render.moving_effects, beside the moving frame's own fenced ms."""
    from viewer.app.dynamic_resolution import settings_at_scale
    from viewer.bench.common import renderer_session
    from viewer.bench.references import orbit_camera
    from viewer.render.settings import Settings
    from viewer.scene import load_scene

    scene = load_scene(scene_spec)
    camera = scene.default_camera(size[0] / size[1])
    pose = orbit_camera(camera, 1.1)  # where the moving frames below end
    log(f"moving picture against the still one ({still_frames} refined frames) ...")
    with renderer_session(size) as r:
        s = Settings()
        s.render.refine_frames = still_frames
        for _ in range(still_frames):
            still = r.render(scene, pose, s, refine=True)
        still_img = still.image().astype(np.float64) / 255.0
        rows = []
        for effects in ("reduced", "all"):
            s2 = Settings()
            s2.render.moving_effects = effects
            moving_settings = settings_at_scale(s2, scale)
            r.resize(size, (max(1, round(size[0] * scale)), max(1, round(size[1] * scale))))
            ms = []
            for k in range(6):  # the orbit's last frames up to the pose: motion as the window has it
                frame = r.render(scene, orbit_camera(camera, 1.1 * (k + 1) / 6), moving_settings)
                ms.append(frame.total_ms)
            d = np.abs(frame.image().astype(np.float64) / 255.0 - still_img).mean(axis=-1)
            mse = float(np.mean(d * d))
            rows.append({"row": f"moving picture vs still, moving_effects={effects}", "ms": float(np.median(ms[2:])),
                         "note": f"scale {scale:g}: MAE {float(d.mean()):.4f}, PSNR {10 * np.log10(1 / max(mse, 1e-12)):.1f} dB "
                                 f"against {still_frames} refined full-size frames; ms: the moving frame (fenced)"})
            r.resize(size)
    return rows


def instance_rows(size=(320, 180), counts=INSTANCE_COUNTS, frames: int = 3, log=progress) -> list[dict]:
    """G-buffer ms against the number of instances of one 12-triangle mesh."""
    from viewer.bench.common import renderer_session
    from viewer.render.settings import Settings
    from viewer.scene import load_scene

    rows = Rows()
    with renderer_session(size) as r:
        for n in counts:
            scene = load_scene(f"demo:instances?n={n}")
            timed = timed_frames(r, scene, None, Settings(), frames)
            ms = float(np.median([f.timings["gbuffer"] for f in timed]))
            log(f"demo:instances?n={n}: G-buffer {ms:.1f} ms")
            # The pass's own cost (clears, the ground) is in every row: the marginal cost per
            # instance, between this count and the one before, is what must stay flat.
            last = rows[-1] if rows else None
            marginal = (ms - last["ms"]) * 1e3 / (n - last["instances"]) if last and n > last["instances"] else None
            rows.append({"row": f"gbuffer, {n} instances", "ms": ms, "instances": n, "per_instance_us": ms * 1e3 / n,
                         "marginal_us": marginal,
                         "note": f"{size[0]}x{size[1]}, {timed[-1].stats['gbuffer_draws']} draw calls, "
                                 f"{ms * 1e3 / n:.2f} us per instance"
                                 + (f", {marginal:.2f} us each since {last['instances']}" if marginal is not None else "")})
    return rows


def baked(scene, t: float):
    """The scene with its skinned and morphed meshes baked, on the CPU, into the pose at t: the
    same triangles, the same picture, no deformation left for the GPU to do."""
    import copy
    from dataclasses import replace

    pose = scene.pose(t)
    out = copy.copy(scene)
    out.meshes = list(scene.meshes)
    out.instances = list(scene.instances)
    for k, inst in enumerate(scene.instances):
        mesh = scene.meshes[inst.mesh]
        if not mesh.deforms:
            continue
        still = replace(mesh, positions=pose.local_positions(scene, k).astype(np.float32),
                        normals=pose.local_normals(scene, k).astype(np.float32), joints=None, skin_weights=None,
                        morph_deltas=None, morph_weights=())
        out.meshes.append(still)
        out.instances[k] = replace(inst, mesh=len(out.meshes) - 1, skin=None, morph_weights=None,
                                   matrix=np.asarray(pose.matrices[k]), gltf_node=None, offset=None)
    out.skins = []
    out.node_graph = None
    return out


def skinning_scenes() -> list[tuple[str, object]]:
    """A 19-joint tube of about 10,000 vertices (made here), and CesiumMan where ../shared is."""
    import json

    from viewer.scene import gltf_builder, load_scene

    out = []
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "tube.gltf"
        path.write_text(json.dumps(gltf_builder.skinned_tube(joints=19, segments=64, rings=160)))
        out.append(("19-joint tube, 10,240 vertices", load_scene(str(path))))
    cesium = Path(__file__).resolve().parents[2].parent / "shared" / "assets" / "CesiumMan" / "glTF-Binary" / "CesiumMan.glb"
    if cesium.exists():
        out.append(("CesiumMan (19 joints)", load_scene(str(cesium))))
    return out


def skinning_rows(sizes=((1280, 720), (320, 180)), frames: int = 7, log=progress) -> list[dict]:
    """G-buffer ms of skinned meshes against the same triangles baked into the pose (the cost of
    skinning alone: same picture, same draws), frames interleaved."""
    from viewer.render.renderer import Renderer
    from viewer.render.settings import Settings
    from viewer.scene.model import Camera

    rows = Rows()
    for size in sizes:
        from viewer.render.gpu.context import create_headless_context, release_context

        ctx = create_headless_context()
        try:
            for label, scene in skinning_scenes():
                t = 0.4 * scene.node_graph.duration
                bare = baked(scene, t)
                camera = Camera.framing(scene.clip_bounds(), aspect=size[0] / size[1])
                a, b = Renderer(ctx, size, timing="fence"), Renderer(ctx, size, timing="fence")
                s = Settings()
                on, off = [], []
                for k in range(frames + 1):
                    fa, fb = a.render(scene, camera, s, time=t), b.render(bare, camera, s, time=t)
                    if k:
                        on.append(fa.timings["gbuffer"])
                        off.append(fb.timings["gbuffer"])
                a.release()
                b.release()
                m_on, m_off = float(np.median(on)), float(np.median(off))
                vertices = sum(len(m.positions) for m in scene.meshes)
                log(f"{label} at {size[0]}x{size[1]}: G-buffer {m_on:.2f} ms skinned, {m_off:.2f} ms not")
                note = f"{size[0]}x{size[1]}, {vertices} vertices; skinning adds {100 * (m_on / m_off - 1):+.0f} %"
                rows.append({"row": f"gbuffer skinned: {label}, {size[0]}x{size[1]}", "ms": m_on, "note": note})
                rows.append({"row": f"gbuffer unskinned: {label}, {size[0]}x{size[1]}", "ms": m_off,
                             "note": "the same triangles baked into the pose on the CPU: the same picture"})
        finally:
            release_context(ctx)
    return rows


def run(scene_spec="demo:atrium", size=(1280, 720), frames: int = 5, window_seconds: float = 6.0,
        instances=INSTANCE_COUNTS, log=progress) -> list[dict]:
    rows, unit = frame_rows(scene_spec, size, frames, log)
    if window_seconds > 0:
        default = window_rows(scene_spec, size, unit, window_seconds, log)
        off = window_rows(scene_spec, size, unit, window_seconds, log, EFFECTS_OFF, ", effects off")[:2]
        for row in default + off:
            row["units"] = row["ms"] / unit
            rows.append(row)
        if np.isfinite(default[0]["ms"]) and np.isfinite(off[0]["ms"]):
            rows.append({"row": "window orbit p50, default / effects off", "ms": float("nan"),
                         "units": default[0]["ms"] / off[0]["ms"], "note": "the ratio (in the units column)"})
    for row in moving_picture_rows(scene_spec, size, log=log):
        row["units"] = row["ms"] / unit
        rows.append(row)
    for row in instance_rows(counts=instances, log=log) + skinning_rows(log=log):
        row["units"] = float("nan")  # other sizes and scenes: not in the frame's unit
        rows.append(row)
    return rows


def table(rows) -> str:
    return markdown_table(rows, COLUMNS)


def plot(rows, path) -> None:
    passes = [r for r in rows if r["row"].startswith("pass ")]
    inst = [r for r in rows if "instances" in r]
    with figure(path, 1, 2, figsize=(11, 4.2)) as (fig, (ax, bx)):
        names = [r["row"][5:] for r in passes]
        ax.barh(names, [r["ms"] for r in passes], color="#4c72b0")
        ax.invert_yaxis()
        frame = next((r for r in rows if r["row"] == "frame"), None)
        ax.set_xlabel("ms per pass (median, fenced)" + (f"; frame {frame['ms']:.0f} ms = {frame['units']:.1f} units" if frame else ""))
        ax.grid(True, axis="x", alpha=0.3)
        if inst:
            bx.loglog([r["instances"] for r in inst], [r["ms"] for r in inst], marker="o", label="G-buffer ms")
            bx.loglog([r["instances"] for r in inst], [r["per_instance_us"] for r in inst], marker=".", linestyle=":",
                      label="us per instance")
            steps = [r for r in inst if r.get("marginal_us") and r["marginal_us"] > 0]
            if steps:
                bx.loglog([r["instances"] for r in steps], [r["marginal_us"] for r in steps], marker="x", linestyle="--",
                          label="us per added instance")
            plain_log_axis(bx, "y")
            from matplotlib.ticker import FuncFormatter, NullFormatter  # counts: 100 ... 100,000, no minor labels

            bx.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{int(round(v)):,}"))
            bx.xaxis.set_minor_formatter(NullFormatter())
            bx.set_xlabel("instances of one mesh (demo:instances, 320x180)")
            bx.legend()
            bx.grid(True, which="both", alpha=0.3)


def main(args) -> int:
    from viewer.cli import parse_size

    counts = tuple(int(c) for c in args.instances.split(",")) if args.instances else INSTANCE_COUNTS
    rows = run(args.scene, parse_size(args.size), args.frames, args.window_seconds, counts)
    return report(rows, table(rows), plot, args)
