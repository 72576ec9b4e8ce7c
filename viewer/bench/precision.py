"""`viewer bench precision`: what each G-buffer encoding of position and normal costs in memory
and loses in precision, against the ray-cast oracle (exact float64 hit points).

One raster pass (shaders/precision_study.frag) writes the same surfaces in every candidate
encoding at once; each is decoded here in float64 and compared per pixel with the oracle:
- position: RGBA32F and RGBA16F camera-relative, RGBA32F world-space (what a renderer without
  camera-relative maths stores), R32F linear view depth times the pixel's ray, and the hardware
  depth buffer unprojected: 24-bit standard Z and 32-bit float reversed Z;
- normal: RGBA32F, RGBA16F, octahedral RG16 unorm, RGB10A2 unorm.
Errors are p99 over pixels away from silhouettes, binned by view depth into near, mid and far
thirds of the covered range, and once more with the scene moved 1e5 units from the origin.
Position error is |p - p_ref| / depth (a pixel's footprint grows with depth); normal error is the
angle in degrees.
"""

from __future__ import annotations

import moderngl
import numpy as np

from viewer.bench.common import Rows, figure, markdown_table, progress, report
from viewer.render.gpu.export import decode_octahedral

GL_RGB10_A2 = 0x8059
OFFSET = (1e5, 1e5, -1e5)
# name -> (components, dtype, internal format); what each costs is in POSITION_ROWS / NORMAL_ROWS
ATTACHMENTS = {
    "pos_rel32": (4, "f4", None), "pos_rel16": (4, "f2", None), "pos_world32": (4, "f4", None),
    "vdepth": (1, "f4", None), "n32": (4, "f4", None), "n16f": (4, "f2", None),
    "n_oct": (2, "nu2", None), "n10": (4, "f4", GL_RGB10_A2),
}
POSITION_ROWS = [
    ("pos_rel32", "RGBA32F camera-relative position", 16),
    ("pos_rel16", "RGBA16F camera-relative position", 8),
    ("pos_world32", "RGBA32F world position (not camera-relative)", 16),
    ("vdepth", "R32F linear view depth x pixel ray (default)", 4),
    ("depth_d24", "24-bit standard depth buffer, unprojected", 4),
    ("depth_f32r", "32-bit float reversed-Z depth, unprojected", 4),
]
NORMAL_ROWS = [
    ("n32", "RGBA32F normal", 16),
    ("n16f", "RGBA16F normal", 8),
    ("n_oct", "octahedral RG16 unorm (default)", 4),
    ("n10", "RGB10A2 unorm xyz", 4),
]


def _read(tex, components, dtype) -> np.ndarray:
    from viewer.render.graph.targets import FORMATS

    np_type = FORMATS[dtype].numpy
    w, h = tex.size
    a = np.frombuffer(tex.read(alignment=1), np_type).reshape(h, w, components)[::-1]
    return a if dtype == "nu2" else a.astype(np.float64)  # unorm stays raw for decode_octahedral


def study_pass(ctx, scene, camera, size, reversed_z: bool) -> dict:
    """Render `scene` once into every candidate encoding; returns the decoded arrays (float64)."""
    from viewer.render.camera import FrameCamera
    from viewer.render.gpu.gl_raw import clip_control, make_depth_float32
    from viewer.render.gpu.gpu_scene import GpuScene
    from viewer.render.gpu.gpu_scene import OPAQUE_MODES
    from viewer.render.settings import Settings
    from viewer.render.gpu.shaders import ShaderLibrary
    from viewer.render.gpu.gpu_scene import set_uniforms

    settings = Settings()
    settings.materials.normal_maps = False  # the oracle interpolates vertex normals
    fcam = FrameCamera.build(camera, size, None, reversed_z)
    shaders = ShaderLibrary(ctx)
    gpu = GpuScene(ctx, scene)
    textures = {}
    for name, (comps, dtype, internal) in ATTACHMENTS.items():
        kw = {"internal_format": internal} if internal else {}
        textures[name] = ctx.texture(size, comps, dtype=dtype, **kw)
    depth = ctx.depth_texture(size)
    depth.compare_func = ""
    if reversed_z:
        make_depth_float32(depth)
    fbo = ctx.framebuffer(list(textures.values()), depth)
    try:
        program = shaders.program("mesh.vert", "precision_study.frag")
        fbo.use()
        ctx.viewport = (0, 0, *size)
        fbo.clear(0.0, 0.0, 0.0, 0.0, depth=fcam.depth_clear)
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.depth_func = fcam.depth_nearer
        if reversed_z:
            clip_control(True)
        set_uniforms(program, {"u_cam_forward": tuple(fcam.forward),
                               "u_camera_position": tuple(float(c) for c in fcam.position)})
        gpu.draw(lambda textures: program, fcam, settings, scene.pose(0.0), OPAQUE_MODES)
        ctx.finish()
        out = {name: _read(textures[name], c, d) for name, (c, d, _) in ATTACHMENTS.items()}
        w, h = size
        out["depth"] = np.frombuffer(depth.read(alignment=1), np.float32).reshape(h, w)[::-1].astype(np.float64)
    finally:
        if reversed_z:
            clip_control(False)
        ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        ctx.detect_framebuffer(0).use()
        fbo.release()
        depth.release()
        for t in textures.values():
            t.release()
        gpu.release()
        shaders.release()
    out["fcam"] = fcam
    return out


def unproject(depth_value: np.ndarray, fcam, reversed_z: bool) -> np.ndarray:
    """Linear view depth from a depth-buffer value, in float64."""
    n, f = fcam.near, fcam.far
    if reversed_z:
        a, b = n / (f - n), f * n / (f - n)
        return b / (depth_value + a)
    z_ndc = depth_value * 2.0 - 1.0
    return 2.0 * n * f / ((f + n) - z_ndc * (f - n))


def positions(study: dict) -> dict:
    """Camera-relative positions (H, W, 3) from each position encoding."""
    fcam = study["fcam"]
    return {"pos_rel32": study["pos_rel32"][..., :3], "pos_rel16": study["pos_rel16"][..., :3],
            "pos_world32": study["pos_world32"][..., :3] - fcam.position,
            "vdepth": fcam.relative_positions(study["vdepth"][..., 0])}


def normals(study: dict) -> dict:
    def unit(v):
        return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-300)

    return {"n32": unit(study["n32"][..., :3]), "n16f": unit(study["n16f"][..., :3]),
            "n_oct": decode_octahedral(study["n_oct"]), "n10": unit(study["n10"][..., :3] * 2.0 - 1.0)}


def measure(ctx, scene, camera, size) -> dict:
    """{encoding: {"near"|"mid"|"far": p99 error}} for one placement of the scene."""
    from viewer.reference.raycast import interior, raycast_gbuffer

    ref = raycast_gbuffer(scene, camera, size)
    eye = np.asarray(camera.position, np.float64)
    ref_pos = ref["position"] - eye
    hit = ref["hit"]
    inner = interior(hit, ref["triangle"], ref["depth"], depth_step=0.01)
    d = np.where(hit, ref["depth"], np.nan)
    standard, reverse = study_pass(ctx, scene, camera, size, False), study_pass(ctx, scene, camera, size, True)
    inner &= (standard["vdepth"][..., 0] > 0) & (reverse["vdepth"][..., 0] > 0)
    pos = positions(standard)
    for name, study, rev in (("depth_d24", standard, False), ("depth_f32r", reverse, True)):
        lin = unproject(study["depth"], study["fcam"], rev)
        pos[name] = study["fcam"].relative_positions(lin)
    nrm = normals(standard)
    lo, hi = np.nanpercentile(d[inner], [0, 100])
    edges = np.linspace(lo, hi, 4)
    bins = {"near": inner & (d <= edges[1]), "mid": inner & (d > edges[1]) & (d <= edges[2]), "far": inner & (d > edges[2])}
    out = {}
    for name, p in pos.items():
        err = np.linalg.norm(p - ref_pos, axis=-1) / np.where(hit, ref["depth"], 1.0)
        out[name] = {b: float(np.percentile(err[m], 99)) for b, m in bins.items()}
    for name, n in nrm.items():
        ang = np.degrees(np.arccos(np.clip(np.sum(n * ref["normal"], axis=-1), -1, 1)))
        enc = np.degrees(np.arccos(np.clip(np.sum(n * nrm["n32"], axis=-1), -1, 1)))  # the encoding alone
        out[name] = {b: float(np.percentile(ang[m], 99)) for b, m in bins.items()}
        out[name]["encoding"] = float(np.percentile(enc[inner], 99))
    out["_depth_range"] = (float(lo), float(hi))
    return out


def run(spec="demo:atrium", size=(640, 360), log=progress) -> list[dict]:
    from viewer.bench.stability import transformed
    from viewer.render.gpu.context import create_headless_context, release_context
    from viewer.scene import load_scene

    scene = load_scene(spec)
    camera = scene.default_camera(size[0] / size[1])
    moved = transformed(scene, 1.0, OFFSET)
    moved_cam = camera.translated(OFFSET)
    ctx = create_headless_context()
    try:
        at_origin = measure(ctx, scene, camera, size)
        log("at the origin done")
        far_away = measure(ctx, moved, moved_cam, size)
    finally:
        release_context(ctx)
    lo, hi = at_origin.pop("_depth_range")
    far_away.pop("_depth_range")
    rows = Rows()
    for kind, table_rows in (("position", POSITION_ROWS), ("normal", NORMAL_ROWS)):
        for key, label, nbytes in table_rows:
            r, f = at_origin[key], far_away[key]
            rows.append({"kind": kind, "encoding": label, "key": key, "bytes": nbytes, "near": r["near"], "mid": r["mid"],
                         "far": r["far"], "far_from_origin": max(f["near"], f["mid"], f["far"]),
                         "encoding_only": r.get("encoding", float("nan")), "scene": spec,
                         "depths": f"{lo:.2f}-{hi:.2f}", "size": f"{size[0]}x{size[1]}"})
    return rows


COLUMNS = [("kind", "", ""), ("encoding", "encoding", ""), ("bytes", "bytes/px", "d"), ("near", "p99 near", ".2e"),
           ("mid", "p99 mid", ".2e"), ("far", "p99 far", ".2e"), ("far_from_origin", "p99 at 1e5 from origin", ".2e"),
           ("encoding_only", "p99 vs float32 normal", ".2e")]


def table(rows) -> str:
    return ("position error: |p - p_ref| / depth; normal error: degrees; p99 over pixels away from edges\n\n"
            + markdown_table(rows, COLUMNS))


def plot(rows, path) -> None:
    with figure(path, 1, 2, figsize=(11, 4.2)) as (fig, axes):
        for ax, kind, unit in ((axes[0], "position", "p99 |p - p_ref| / depth"), (axes[1], "normal", "p99 angle (degrees)")):
            shown = sorted((r for r in rows if r["kind"] == kind), key=lambda r: (r["bytes"], -r["mid"]))
            previous = None
            for r in shown:
                for key, marker in (("mid", "o"), ("far_from_origin", "x")):
                    ax.scatter(r["bytes"], max(r[key], 1e-12), marker=marker, s=40, color="tab:blue" if key == "mid" else "tab:red")
                # Encodings of one size with nearly equal errors would print their labels on top of each other:
                # step each such label down a line.
                close = previous is not None and previous[0] == r["bytes"] and previous[1] / max(r["mid"], 1e-12) < 2.0
                dy = previous[2] - 10 if close else 0
                ax.annotate(r["encoding"], (r["bytes"], max(r["mid"], 1e-12)), textcoords="offset points",
                            xytext=(8, dy - 3), fontsize=7)  # the table's names, not the codes
                previous = (r["bytes"], max(r["mid"], 1e-12), dy)
            ax.set_yscale("log")
            ax.margins(x=0.12, y=0.12)
            ax.set_xlabel("bytes per pixel")
            ax.set_ylabel(unit)
            ax.set_title(f"{kind}: o = mid depth, x = 1e5 from the origin")
            ax.grid(True, which="both", alpha=0.3)


def main(args) -> int:
    from viewer.cli import parse_size

    rows = run(args.scene, parse_size(args.size))
    return report(rows, table(rows), plot, args)
