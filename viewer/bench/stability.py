"""`viewer bench stability`: the numerically hard cases, each with its reference and its bound.

Every case is rendered twice. Once with every pass forced on (plan.prune = false, AO, bloom, AA and
motion blur on, with a shutter so that velocity is live), and every target that plan allocates is
read back and must hold only finite values. Once with the settings its reference needs, and the
error against that reference must stay within the case's bound. tests/test_stability.py runs the
same cases as tests; this module is the one list of them.

References: the forward renderer (max LDR difference in 1/255), the ray-cast G-buffer (normal angle,
position error relative to depth, pixels showing the wrong surface), the ray-traced AO (MAE), the
float64 CPU shading (viewer/reference/shading.py, relative HDR error), or the same scene rendered
where it is easy (at the origin, at unit size).
"""

from __future__ import annotations

import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from viewer.bench import stability_lighting, stability_transmission
from viewer.bench.common import Rows, figure, plain_log_axis, progress
from viewer.reference.raycast import interior
from viewer.bench.stability_checks import (SIZE, Session, cpu_relative_error, forward_error, nonfinite_in, nonfinite_targets,
                                           oracle_errors, quad_stack_depth)
from viewer.bench.stability_scenes import (DEGENERATE_OBJ, DEPTH_CAMERA, PAIR_DEPTHS, degenerate_gltf, depth_stack,
                                           framed, grazing_camera, grazing_scene, hdr_scene, room, transformed)
from viewer.render.settings import without_filters
from viewer.scene.demos import load_demo
from viewer.scene.model import Camera


@dataclass
class Case:
    name: str
    what: str  # the hard case, in a sentence
    metric: str  # what `error` measures
    bound: float  # error <= bound passes
    measure: Callable  # (Session) -> (error, finiteness frames [(scene, camera, size)], note)


@dataclass
class Result:
    case: str
    what: str
    metric: str
    error: float
    bound: float
    nonfinite: list = field(default_factory=list)
    ms: float = 0.0
    note: str = ""

    @property
    def ok(self) -> bool:
        return not self.nonfinite and self.error <= self.bound




# ---- settings -------------------------------------------------------------------------------




# ---- the checks every case shares ---------------------------------------------------------------












# ---- scenes ---------------------------------------------------------------------------------










# ---- the cases ------------------------------------------------------------------------------


def _inside_volume(session):
    sc = room([dict(type="point", position=(0.0, 2.0, 0.5), intensity=6.0, range=6.0),
               dict(type="spot", position=(-1.0, 3.5, 1.0), direction=(0.2, -1.0, -0.3), intensity=20.0, range=5.0,
                    inner_cone=0.3, outer_cone=0.5)]).build()
    cam = Camera((0.2, 1.6, 1.2), (0.4, 1.0, -1.5), fov_y=70, near=0.05, far=20)  # inside both volumes
    return forward_error(session, sc, cam), [(sc, cam, SIZE)], "camera inside a point and a spot volume"


def _near_plane_cuts(session):
    sc = room([dict(type="point", position=(0.0, 1.5, 1.45), intensity=3.0, range=2.5)]).build()
    cam = Camera((0.0, 1.5, 1.9), (0.0, 1.2, -2.0), fov_y=60, near=0.6, far=20)  # near plane through the sphere
    return forward_error(session, sc, cam), [(sc, cam, SIZE)], "the near plane cuts the volume"


def _light_on_surface(session):
    sc = room([dict(type="point", position=(-0.8, 0.0, 0.3), intensity=4.0, range=3.0),  # on the floor
               dict(type="point", position=(0.6, 0.4, -0.5), intensity=4.0, range=3.0),  # inside the block
               dict(type="point", position=(-2.0, 2.0, 0.0), intensity=4.0, range=3.0)]).build()  # on the wall
    cam = Camera((0.0, 2.5, 1.8), (0.0, 0.3, -0.5), fov_y=70, near=0.05, far=20)
    # A light in a surface's plane gives that surface n.l = 0, but positions carry float32 rounding
    # (1e-7 x depth), and right next to the light n.l x I / d^2 turns that into visible light. The
    # two paths round differently there: the bound is on how many pixels that touches.
    ref = session.render(sc, cam, without_filters(lighting__technique="forward")).image().astype(int)
    worst, frac = 0, 0.0
    for t in ("volumes", "tiled"):
        d = np.abs(session.render(sc, cam, without_filters(lighting__technique=t)).image().astype(int) - ref).max(axis=-1)
        worst, frac = max(worst, int(d.max())), max(frac, float((d > 1).mean()))
    return frac, [(sc, cam, SIZE)], f"lights on the floor, on a wall, inside a block; max difference {worst}/255"






def _grazing_lighting(session):
    sc, cam = grazing_scene(), grazing_camera()
    return forward_error(session, sc, cam), [(sc, cam, SIZE)], "view and light 0.03-3 deg from the floor"


def _grazing_gbuffer(session):
    sc, cam = grazing_scene(), grazing_camera()
    e = oracle_errors(session, sc, cam)
    return e["angle_p99"], [], f"position p99 {e['position_p99']:.1e} x depth, wrong surface {e['wrong_surface']:.2%}"


def _grazing_ssao(session):
    from viewer.reference.ao import reference_ao
    from viewer.render.lighting.ao_params import ssao_radius
    from viewer.render.settings import Settings

    sc = grazing_scene()
    cam = Camera((0.0, 0.15, 4.0), (0.0, 0.0, -20.0), fov_y=50, near=0.01, far=200)
    s = Settings()
    frame = session.render(sc, cam, s)
    ao = frame.target(frame.plan.produced("ao")).astype(np.float64)  # what lighting multiplies by
    ref = reference_ao(sc, cam, SIZE, radius=ssao_radius(sc, s), samples=128, progress=False).ao.astype(np.float64)
    hit = np.isfinite(ref) & (frame.target("vdepth") > 0)
    return float(np.abs(ao - ref)[hit].mean()), [], "SSAO at grazing angles against ray-traced AO"










ROOM_LIGHTS = [dict(type="point", position=(0.0, 2.0, 0.5), intensity=6.0, range=6.0),
               dict(type="spot", position=(-1.0, 3.5, 1.0), direction=(0.2, -1.0, -0.3), intensity=20.0, range=5.0,
                    inner_cone=0.3, outer_cone=0.5)]


def _room_camera(projection: str) -> Camera:
    """Inside both room lights' volumes: orthographic (2.4 units high), or perspective with no far plane."""
    if projection == "orthographic":
        return Camera((0.2, 1.6, 1.2), (0.4, 1.0, -1.5), near=0.05, far=20, projection="orthographic", ortho_height=1.2)
    return Camera((0.2, 1.6, 1.2), (0.4, 1.0, -1.5), fov_y=70, near=0.05, far=float("inf"))


def _projection_lighting(projection: str):
    def measure(session):
        sc, cam = room(ROOM_LIGHTS).build(), _room_camera(projection)
        return forward_error(session, sc, cam), [(sc, cam, SIZE)], f"{projection} camera inside a point and a spot volume"
    return measure


def _projection_gbuffer(projection: str):
    def measure(session):
        sc, cam = room(ROOM_LIGHTS).build(), _room_camera(projection)
        e = oracle_errors(session, sc, cam)
        return e["position_p99"], [], f"normal p99 {e['angle_p99']:.2g} deg, wrong surface {e['wrong_surface']:.2%}"
    return measure


def _projection_ssao(projection: str):
    def measure(session):
        from viewer.reference.ao import reference_ao
        from viewer.render.lighting.ao_params import ssao_radius
        from viewer.render.settings import Settings

        sc, cam = room(ROOM_LIGHTS).build(), _room_camera(projection)
        s = Settings()
        frame = session.render(sc, cam, s)
        ao = frame.target(frame.plan.produced("ao")).astype(np.float64)
        ref = reference_ao(sc, cam, SIZE, radius=ssao_radius(sc, s), samples=128, progress=False).ao.astype(np.float64)
        hit = np.isfinite(ref) & (frame.target("vdepth") > 0)
        return float(np.abs(ao - ref)[hit].mean()), [], f"SSAO through an {projection} projection against ray-traced AO"
    return measure


def _near_far(depth: str):
    def measure(session):
        sc, quads = depth_stack()
        s = without_filters(render__view="albedo", gbuffer__depth=depth)
        got = session.render(sc, DEPTH_CAMERA, s).target("vdepth").astype(np.float64)
        ref = quad_stack_depth(quads, DEPTH_CAMERA, SIZE)
        hit = np.isfinite(ref)
        inner = interior(hit)
        # Wrong: a surface 2e-3 of the depth away (the other of the pair), or none at all.
        bad = inner & ((got <= 0) | (np.abs(got - np.where(hit, ref, 0)) > 1e-3 * np.where(hit, ref, 1)))
        wrong = bad[inner]
        per_pair = []
        for z in PAIR_DEPTHS:
            at = inner & (np.abs(ref - z) < 0.01 * z)
            per_pair.append(f"{z:g}: {bad[at].mean():.0%}" if at.any() else f"{z:g}: -")
        note = f"{int(inner.sum())} px; wrong by distance " + ", ".join(per_pair)
        return float(wrong.mean()), [(sc, DEPTH_CAMERA, SIZE)], note
    return measure


def _far_from_origin(session):
    base = load_demo("demo:cornell")
    moved = transformed(base, 1.0, (1e5, -1e5, 1e5))
    cam0 = framed(transformed(base, 1.0))
    cam = cam0.translated((1e5, -1e5, 1e5))
    from viewer.render.settings import Settings

    s = Settings()
    a = session.render(transformed(base, 1.0), cam0, s).image().astype(int)
    b = session.render(moved, cam, s).image().astype(int)
    return float(np.abs(a - b).max()), [(moved, cam, SIZE)], "demo:cornell at (1e5, -1e5, 1e5) against it at the origin"


def _scaled(scale: float):
    def measure(session):
        from viewer.render.settings import Settings

        base = transformed(load_demo("demo:cornell"), 1.0)
        big = transformed(load_demo("demo:cornell"), scale)
        s = Settings()  # AO on: its radius follows the scene (ssao.radius = 0 is 4 % of the diagonal)
        a = session.render(base, framed(base), s).image().astype(int)
        b = session.render(big, framed(big), s).image().astype(int)
        return float(np.abs(a - b).max()), [(big, framed(big), SIZE)], f"demo:cornell x {scale:g}, automatic camera, AO radius and ranges"
    return measure






MOVES = ((1.0, (1e5, -1e5, 1e5)), (1e-3, (0.0, 0.0, 0.0)), (1e4, (0.0, 0.0, 0.0)))  # (scale, offset)


def _moved_and_scaled(session, changes: dict, picture=None, reduce=np.max):
    """demo:cornell at the origin against it 1e5 from the origin, x 1e-3 and x 1e4, with settings
    `changes` (group__key = value): the largest `reduce` of |picture - at the origin| (picture:
    the image, 0-255, by default), and the frames, for the finiteness check."""
    from viewer.render.settings import Settings

    s = Settings()
    for key, value in changes.items():
        group, leaf = key.split("__")
        setattr(getattr(s, group), leaf, value)
    picture = picture or (lambda frame: frame.image().astype(int))
    base = transformed(load_demo("demo:cornell"), 1.0)
    at_origin = picture(session.render(base, framed(base), s))
    err, frames = 0.0, []
    for scale, offset in MOVES:
        sc = transformed(load_demo("demo:cornell"), scale, offset)
        cam = framed(transformed(load_demo("demo:cornell"), scale)).translated(offset)
        err = max(err, float(reduce(np.abs(picture(session.render(sc, cam, s)) - at_origin))))
        frames.append((sc, cam, SIZE, changes))
    return err, frames, base


def _smaa_invariance(session):
    """SMAA sees only the finished image: moved 1e5 from the origin, or scaled by 1e-3 and 1e4,
    the picture and its antialiasing stay the same; a grazing view and 1-pixel-wide images run."""
    changes = {"aa__mode": "smaa"}
    err, frames, base = _moved_and_scaled(session, changes)
    grazing = Camera((0.0, 0.15, 4.0), (0.0, 0.0, -20.0), fov_y=50, near=0.01, far=200)
    frames += [(base, grazing, SIZE, changes), (base, framed(base, (1, 64)), (1, 64), changes),
               (base, framed(base, (64, 1)), (64, 1), changes)]
    return err, frames, "aa.mode = smaa: demo:cornell at 1e5, x 1e-3, x 1e4 against it at the origin; grazing; 1 x 64, 64 x 1"


def _taa_far_and_scaled(session):
    """Temporal AA: four frames of a small orbit (history and velocity live) of demo:cornell 1e5
    from the origin, x 1e-3 and x 1e4 against the same at the origin; every frame's history and
    picture finite, also grazing and at 1 x 1, 1 x 64 and 64 x 1."""
    from viewer.bench.references import orbit_camera
    from viewer.render.settings import Settings

    s = Settings()
    s.aa.mode = "taa"

    def orbit(sc, cam, size=SIZE):
        r = session.renderer(size)
        r.reset_history()
        bad = set()
        for k in range(4):
            frame = r.render(sc, orbit_camera(cam, 0.5 * k), s, time=0.05 * k)
            bad |= set(nonfinite_in(frame))
        return frame.image().astype(int), sorted(bad)

    base = transformed(load_demo("demo:cornell"), 1.0)
    at_origin, bad = orbit(base, framed(base))
    err = 0.0
    for scale, offset in MOVES:
        sc = transformed(load_demo("demo:cornell"), scale, offset)
        cam = framed(transformed(load_demo("demo:cornell"), scale)).translated(offset)
        image, more = orbit(sc, cam)
        err, bad = max(err, float(np.abs(image - at_origin).max())), bad + more
    grazing = Camera((0.0, 0.15, 4.0), (0.0, 0.0, -20.0), fov_y=50, near=0.01, far=200)
    for cam, size in ((grazing, SIZE), (framed(base, (1, 1)), (1, 1)), (framed(base, (1, 64)), (1, 64)),
                      (framed(base, (64, 1)), (64, 1))):
        bad += orbit(base, cam, size)[1]
    if bad:  # a non-finite target in any frame of the orbits: no bound can hold
        err = float("inf")
    changes = {"aa__mode": "taa"}
    frames = [(base, grazing, SIZE, changes), (base, framed(base, (1, 1)), (1, 1), changes)]
    return err, frames, ("aa.mode = taa, 4 frames of an orbit: demo:cornell at 1e5, x 1e-3, x 1e4 against it at the origin; "
                         "grazing, 1 x 1, 1 x 64, 64 x 1 finite in every frame")


def _baked_far_and_scaled(session):
    """ssao.baked: the lightmap is unwrapped in texel units about the scene's centre and the rays
    scale with R, so demo:cornell 1e5 from the origin, x 1e-3 and x 1e4 bakes the same AO."""
    def ao(frame):
        return np.where(frame.target("vdepth") > 0, frame.target(frame.plan.resolve("ao")).astype(np.float64), 0.0)

    err, frames, _ = _moved_and_scaled(session, {"ssao__baked": True, "ssao__baked_texels": 4.0}, ao,
                                       lambda d: np.percentile(d, 99))
    return err, frames, "ssao.baked, 4 texels per R: demo:cornell at 1e5, x 1e-3, x 1e4 against it at the origin"


def _second_layer_far_and_scaled(session):
    """ssao.layers = 2: the second depth layer's separation and the AO march scale with R, so the
    final image of demo:cornell 1e5 from the origin, x 1e-3 and x 1e4 is the same."""
    err, frames, _ = _moved_and_scaled(session, {"ssao__layers": 2})
    return err, frames, "ssao.layers = 2: demo:cornell at 1e5, x 1e-3, x 1e4 against it at the origin"


def _guard_band_far_and_scaled(session):
    """ssao.guard_band = 0.15: the band's depth and the AO march follow the camera and R, so
    demo:cornell 1e5 from the origin, x 1e-3 and x 1e4 looks the same; 1 x 1 and 37 x 13 run."""
    changes = {"ssao__guard_band": 0.15}
    err, frames, base = _moved_and_scaled(session, changes)
    frames += [(base, framed(base, (1, 1)), (1, 1), changes), (base, framed(base, (37, 13)), (37, 13), changes)]
    return err, frames, "ssao.guard_band = 0.15: demo:cornell at 1e5, x 1e-3, x 1e4 against it at the origin; 1 x 1, 37 x 13"


def _degenerate(session):
    from viewer.scene import load_scene

    with tempfile.TemporaryDirectory() as tmp:
        obj = Path(tmp) / "degenerate.obj"
        obj.write_text(DEGENERATE_OBJ)
        scenes = [load_scene(str(obj)), load_scene(str(degenerate_gltf(Path(tmp) / "degenerate.gltf")))]
    cam = Camera((0.5, 2.0, 2.5), (0.0, 0.3, 0.0), fov_y=50, near=0.05, far=20)
    repaired = "; ".join(", ".join(f"{k} {v}" for k, v in sorted(sc.repairs.items())) for sc in scenes)
    error = max(forward_error(session, sc, cam) for sc in scenes)
    return error, [(sc, cam, SIZE) for sc in scenes], f"repaired at load: {repaired}"




def _hdr(intensity: float):
    def measure(session):
        sc = hdr_scene(intensity)
        cam = Camera((0.0, 2.0, 1.0), (0.0, 0.4, -5.0), fov_y=50, near=0.05, far=200)
        err = cpu_relative_error(session, sc, cam)
        return err, [(sc, cam, SIZE)], f"lights, ambient at {intensity:g}; black albedo, white emission"
    return measure


def _size(size):
    def measure(session):
        sc = load_demo("demo:spheres")
        cam = framed(sc, size)
        return forward_error(session, sc, cam, size), [(sc, cam, size)], f"{size[0]}x{size[1]}"
    return measure


CASES: list[Case] = [
    Case("inside_volume", "camera inside light volumes", "max |deferred - forward| /255", 1, _inside_volume),
    Case("near_plane_cuts_volume", "a volume crossing the near plane", "max |deferred - forward| /255", 1, _near_plane_cuts),
    Case("light_on_surface", "lights on and inside surfaces", "pixels > 1/255 off the forward renderer", 0.002, _light_on_surface),
    Case("grazing_lighting", "grazing view and light", "max |deferred - forward| /255", 1, _grazing_lighting),
    Case("grazing_gbuffer", "grazing view: normals and positions", "p99 normal angle vs ray cast (deg)", 0.05, _grazing_gbuffer),
    Case("grazing_ssao", "grazing view: SSAO", "MAE vs ray-traced AO", 0.08, _grazing_ssao),
    Case("orthographic_lighting", "an orthographic camera inside light volumes", "max |deferred - forward| /255", 1,
         _projection_lighting("orthographic")),
    Case("orthographic_gbuffer", "an orthographic camera: positions rebuilt from depth", "p99 position error / depth vs ray cast",
         1e-3, _projection_gbuffer("orthographic")),
    Case("orthographic_ssao", "an orthographic camera: SSAO", "MAE vs ray-traced AO", 0.08, _projection_ssao("orthographic")),
    Case("infinite_far", "a perspective camera without a far plane (glTF without zfar)", "max |deferred - forward| /255", 1,
         _projection_lighting("infinite")),
    Case("infinite_far_gbuffer", "no far plane: positions rebuilt from depth", "p99 position error / depth vs ray cast", 1e-3,
         _projection_gbuffer("infinite")),
    Case("near_far_1e9", "near 1e-4, far 1e5 (reversed-Z float depth)", "pixels showing the wrong surface", 0.005,
         _near_far("reversed")),
    Case("near_far_1e9_d24", "near 1e-4, far 1e5 with 24-bit standard depth, for comparison", "pixels showing the wrong surface",
         float("inf"), _near_far("standard")),
    Case("far_from_origin", "a scene 1e5 from the origin", "max |moved - at origin| /255", 1, _far_from_origin),
    Case("tiny_scene", "a scene 2 mm across", "max |x 1e-3 - x 1| /255", 2, _scaled(1e-3)),
    Case("huge_scene", "a scene 20 km across", "max |x 1e4 - x 1| /255", 2, _scaled(1e4)),
    Case("smaa_far_and_scaled", "SMAA 1x: 1e5 from the origin, x 1e-3, x 1e4, grazing, one-pixel-wide images",
         "max |moved or scaled - at origin| /255", 2, _smaa_invariance),
    Case("taa_far_and_scaled", "temporal AA: 1e5 from the origin, x 1e-3, x 1e4, grazing, 1 x 1 and one-pixel-wide images",
         "max |moved or scaled - at origin| /255", 2, _taa_far_and_scaled),
    Case("baked_ao_far_and_scaled", "baked AO: 1e5 from the origin, x 1e-3, x 1e4", "p99 |AO moved or scaled - at origin|",
         0.02, _baked_far_and_scaled),
    Case("second_layer_far_and_scaled", "AO with a second depth layer: 1e5 from the origin, x 1e-3, x 1e4",
         "max |moved or scaled - at origin| /255", 2, _second_layer_far_and_scaled),
    Case("guard_band_far_and_scaled", "AO with a guard band: 1e5 from the origin, x 1e-3, x 1e4, 1 x 1, 37 x 13",
         "max |moved or scaled - at origin| /255", 2, _guard_band_far_and_scaled),
    Case("degenerate_input", "zero-area triangles, NaN, zero and missing normals", "max |deferred - forward| /255", 1, _degenerate),
    Case("hdr_dim", "lights at 1e-6", "p99 relative HDR error vs float64 CPU", 0.02, _hdr(1e-6)),
    Case("hdr_bright", "lights at 1e6, overlapping", "p99 relative HDR error vs float64 CPU", 0.02, _hdr(1e6)),
    Case("size_1x1", "a 1 x 1 image", "max |deferred - forward| /255", 1, _size((1, 1))),
    Case("size_1x4096", "a 1 x 4096 image", "max |deferred - forward| /255", 1, _size((1, 4096))),
    Case("size_4096x1", "a 4096 x 1 image", "max |deferred - forward| /255", 1, _size((4096, 1))),
    Case("size_odd", "a 37 x 23 image", "max |deferred - forward| /255", 1, _size((37, 23))),
]
CASES += stability_lighting.cases(Case)  # shadows and environments
CASES += stability_transmission.cases(Case)  # light through surfaces
BY_NAME = {c.name: c for c in CASES}


def run_case(session: Session, case: Case) -> Result:
    t0 = time.perf_counter()
    error, frames, note = case.measure(session)
    bad = []
    for sc, cam, size, *changes in frames:  # a frame may carry settings changes (a dict) too
        bad += [t for t in nonfinite_targets(session, sc, cam, size, **(changes[0] if changes else {})) if t not in bad]
    return Result(case.name, case.what, case.metric, float(error), case.bound, bad, (time.perf_counter() - t0) * 1e3, note)


def run(names=None, log=progress) -> list[dict]:
    from viewer.render.gpu.context import create_headless_context, release_context

    ctx = create_headless_context()
    session = Session(ctx)
    rows = Rows()
    try:
        for case in [BY_NAME[n] for n in names] if names else CASES:
            r = run_case(session, case)
            rows.append({"case": r.case, "what": r.what, "metric": r.metric, "error": r.error, "bound": r.bound,
                         "finite": not r.nonfinite, "nonfinite": ", ".join(r.nonfinite) or "-",
                         "ok": "yes" if r.ok else "NO", "ms": r.ms, "note": r.note})
            log(f"{r.case}: {r.error:.4g} (bound {r.bound:g}) {'ok' if r.ok else 'FAILED'}")
    finally:
        session.release()
        release_context(ctx)
    return rows


COLUMNS = [("case", "case", ""), ("what", "hard case", ""), ("metric", "error measured", ""), ("error", "error", ".4g"),
           ("bound", "bound", "g"), ("finite", "all targets finite", ""), ("ok", "ok", ""), ("ms", "ms", ".0f"), ("note", "note", "")]


def table(rows) -> str:
    from viewer.bench.common import markdown_table

    return markdown_table(rows, COLUMNS)


def plot(rows, path) -> None:
    shown = [r for r in rows if np.isfinite(r["bound"])]
    with figure(path, figsize=(9, 0.32 * len(shown) + 1.2)) as (fig, ax):
        ratio = [max(r["error"] / r["bound"], 1e-4) if r["bound"] > 0 else (0.0 if r["error"] == 0 else 10.0) for r in shown]
        ax.barh(range(len(shown)), [max(v, 1e-4) for v in ratio], color=["tab:green" if r["ok"] == "yes" else "tab:red" for r in shown])
        ax.axvline(1.0, color="k", linestyle=":")
        plain_log_axis(ax, "x")
        ax.set_yticks(range(len(shown)), [r["case"] for r in shown], fontsize=8)
        ax.invert_yaxis()
        ax.set_xlabel("error / bound (at or left of the line passes; an error of 0 is drawn at 1e-4)")
        ax.set_title("hard cases: error against each case's bound")


def main(args) -> int:
    from viewer.bench.common import report
    from viewer.errors import ViewerError

    unknown = [n for n in (args.cases or []) if n not in BY_NAME]
    if unknown:
        raise ViewerError(f"unknown stability case '{unknown[0]}' (known: {', '.join(BY_NAME)})")
    rows = run(args.cases or None)
    report(rows, table(rows), plot, args)
    return 0 if all(r["ok"] == "yes" for r in rows) else 1
