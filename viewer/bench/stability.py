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

import copy
import dataclasses
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
from viewer.bench import common
from viewer.bench.common import figure, progress
from viewer.reference.raycast import interior
from viewer.scene import shapes, transforms
from viewer.scene.demos import SceneBuilder, load_demo
from viewer.scene.model import Camera, Scene

SIZE = (160, 96)
FLOAT_DTYPES = ("f2", "f4")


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


class Session(common.Session):
    default_size = SIZE


# ---- settings -------------------------------------------------------------------------------


def isolated(**changes):
    """Lighting alone: no AO, glow, AA or motion blur (the references have none)."""
    from viewer.render.settings import Settings, set_value

    s = Settings()
    s.ssao.enabled = False
    s.bloom.enabled = False
    s.aa.mode = "none"
    s.motion_blur.enabled = False
    for key, value in changes.items():
        set_value(s, key.replace("__", "."), value, "stability")
    return s


def everything():
    from viewer.render.settings import Settings

    s = Settings()
    s.plan.prune = False  # every pass that the settings do not disable runs
    s.motion_blur.enabled = True
    return s


# ---- the checks every case shares ---------------------------------------------------------------


def nonfinite_targets(session: Session, scene, camera, size=SIZE) -> list[str]:
    """Targets holding NaN or Inf after a frame with every pass forced on."""
    return nonfinite_in(session.render(scene, camera, everything(), size, shutter=0.02))


def nonfinite_in(frame) -> list[str]:
    """The float targets of a frame's plan that hold NaN or Inf, read back from the GPU."""
    bad = []
    for name, d in frame.plan.targets.items():
        if (d.depth or d.dtype in FLOAT_DTYPES) and not np.isfinite(frame.target(name).astype(np.float64)).all():
            bad.append(name)
    return bad


def forward_error(session: Session, scene, camera, size=SIZE, techniques=("volumes", "tiled"), **changes) -> float:
    """Max LDR difference (in 1/255) of the deferred techniques against the forward renderer."""
    ref = session.render(scene, camera, isolated(lighting__technique="forward", **changes), size).image().astype(int)
    worst = 0
    for t in techniques:
        img = session.render(scene, camera, isolated(lighting__technique=t, **changes), size).image().astype(int)
        worst = max(worst, int(np.abs(img - ref).max()))
    return float(worst)


def oracle_errors(session: Session, scene, camera, size=SIZE, **changes) -> dict:
    """The G-buffer against the ray-cast one: p99 normal angle (degrees), p99 position error / depth,
    and the fraction of covered pixels where the two see surfaces more than 0.1 % of depth apart."""
    from viewer.reference.raycast import raycast_gbuffer
    from viewer.render.export import gbuffer_arrays

    s = isolated(render__view="albedo", materials__normal_maps=False, **changes)
    g = gbuffer_arrays(session.render(scene, camera, s, size))
    ref = raycast_gbuffer(scene, camera, size)
    both = np.isfinite(g["depth"]) & ref["hit"]
    inner = both & interior(ref["hit"])
    cos = np.clip(np.sum(g["normal"][inner] * ref["normal"][inner], axis=-1), -1, 1)
    pos = np.linalg.norm(g["position"][inner] - ref["position"][inner], axis=-1) / ref["depth"][inner]
    wrong = np.abs(g["depth"][inner] - ref["depth"][inner]) > 1e-3 * ref["depth"][inner]
    covered = max(int(inner.sum()), 1)
    return {"angle_p99": float(np.percentile(np.degrees(np.arccos(cos)), 99)) if inner.any() else 0.0,
            "position_p99": float(np.percentile(pos, 99)) if inner.any() else 0.0,
            "wrong_surface": float(wrong.sum() / covered), "pixels": int(inner.sum())}


def cpu_relative_error(session: Session, scene, camera, size=SIZE, **changes) -> float:
    """p99 relative error of the HDR target against the float64 CPU shading, away from edges."""
    from viewer.reference.shading import shade

    s = isolated(**changes)
    hdr = session.render(scene, camera, s, size).target("hdr")[..., :3].astype(np.float64)
    ref = shade(scene, camera, size, s)
    m = interior(ref["hit"], ref["triangle"], ref["depth"], depth_step=0.02)
    peak = np.maximum(ref["hdr"].max(axis=-1), 1e-30)
    rel = np.abs(hdr - ref["hdr"]).max(axis=-1) / peak
    return float(np.percentile(rel[m], 99))


# ---- scenes ---------------------------------------------------------------------------------


def room(lights, albedo=(0.7, 0.7, 0.7), size=4.0) -> SceneBuilder:
    """A closed box room (walls facing in) with a block in it."""
    b = SceneBuilder("room")
    wall = b.material("wall", base_color=(*albedo, 1.0), roughness=0.7)
    block = b.material("block", base_color=(0.8, 0.5, 0.3, 1.0), roughness=0.4)
    h = size / 2
    b.add(wall, shapes.quad((-h, 0, h), (size, 0, 0), (0, 0, -size)))  # floor
    b.add(wall, shapes.quad((-h, size, -h), (size, 0, 0), (0, 0, size)))  # ceiling
    b.add(wall, shapes.quad((-h, 0, -h), (size, 0, 0), (0, size, 0)))  # back
    b.add(wall, shapes.quad((h, 0, h), (-size, 0, 0), (0, size, 0)))  # front
    b.add(wall, shapes.quad((-h, 0, h), (0, 0, -size), (0, size, 0)))  # left
    b.add(wall, shapes.quad((h, 0, -h), (0, 0, size), (0, size, 0)))  # right
    b.add(block, shapes.box((0.8, 0.8, 0.8)), transforms.translation((0.6, 0.4, -0.5)))
    for kw in lights:
        b.light(**kw)
    return b


def floor_and_box(albedo=(0.6, 0.6, 0.6)) -> SceneBuilder:
    b = SceneBuilder("floor")
    floor = b.material("floor", base_color=(*albedo, 1.0), roughness=0.6)
    block = b.material("block", base_color=(0.3, 0.5, 0.8, 1.0), roughness=0.5)
    b.add(floor, shapes.quad((-50, 0, 50), (100, 0, 0), (0, 0, -100), 1, (20, 20)))
    b.add(block, shapes.box((1.0, 1.0, 1.0)), transforms.translation((0.0, 0.5, -6.0)))
    return b


def transformed(scene: Scene, scale: float, offset=(0.0, 0.0, 0.0)) -> Scene:
    """The scene scaled about the origin and moved by `offset`, lights too: positions and ranges
    scale, intensities by scale^2 so that irradiance stays the same."""
    out = copy.copy(scene)
    m = transforms.translation(offset) @ transforms.scaling(scale)
    out.instances = [dataclasses.replace(i, matrix=m @ i.matrix) for i in scene.instances]
    out.lights = []
    for l in scene.lights:
        moved = dataclasses.replace(l, position=tuple(np.asarray(l.position, float) * scale + offset))
        if l.type != "directional":
            moved.range = l.range * scale
            moved.intensity = l.intensity * scale ** 2
        out.lights.append(moved)
    out.camera = None  # the automatic camera frames it
    out.__dict__.pop("_material_traits", None)
    return out


def framed(scene: Scene, size=SIZE, direction=(0.6, 0.45, 1.0)) -> Camera:
    return Camera.framing(scene.bounds(), direction=direction, aspect=size[0] / size[1])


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
    ref = session.render(sc, cam, isolated(lighting__technique="forward")).image().astype(int)
    worst, frac = 0, 0.0
    for t in ("volumes", "tiled"):
        d = np.abs(session.render(sc, cam, isolated(lighting__technique=t)).image().astype(int) - ref).max(axis=-1)
        worst, frac = max(worst, int(d.max())), max(frac, float((d > 1).mean()))
    return frac, [(sc, cam, SIZE)], f"lights on the floor, on a wall, inside a block; max difference {worst}/255"


def _grazing_camera():
    return Camera((0.0, 0.02, 10.0), (0.0, 0.0, -40.0), fov_y=40, near=0.01, far=200)  # 0.03 deg above the floor


def _grazing_scene():
    b = floor_and_box()
    b.light(type="directional", direction=(0.2, -0.05, -1.0), intensity=2.0)  # grazing light too
    b.light(type="point", position=(1.0, 0.3, 2.0), intensity=2.0, range=5.0)
    return b.build()


def _grazing_lighting(session):
    sc, cam = _grazing_scene(), _grazing_camera()
    return forward_error(session, sc, cam), [(sc, cam, SIZE)], "view and light 0.03-3 deg from the floor"


def _grazing_gbuffer(session):
    sc, cam = _grazing_scene(), _grazing_camera()
    e = oracle_errors(session, sc, cam)
    return e["angle_p99"], [], f"position p99 {e['position_p99']:.1e} x depth, wrong surface {e['wrong_surface']:.2%}"


def _grazing_ssao(session):
    from viewer.reference.ao import reference_ao
    from viewer.render.ao_params import ssao_radius
    from viewer.render.settings import Settings

    sc = _grazing_scene()
    cam = Camera((0.0, 0.15, 4.0), (0.0, 0.0, -20.0), fov_y=50, near=0.01, far=200)
    s = Settings()
    s.render.view = "ao_blurred"
    frame = session.render(sc, cam, s)
    ao = frame.target("ao_blurred").astype(np.float64)
    ref = reference_ao(sc, cam, SIZE, radius=ssao_radius(sc, s), samples=128, progress=False).ao.astype(np.float64)
    hit = np.isfinite(ref) & (frame.target("vdepth") > 0)
    return float(np.abs(ao - ref)[hit].mean()), [], "SSAO at grazing angles against ray-traced AO"


PAIR_DEPTHS = (0.01, 1.0, 100.0, 5000.0, 50000.0)


def _depth_stack():
    """Pairs of parallel quads facing the camera, the second 0.2 % of the distance behind the
    first, from 0.01 to 50,000 units away: only a depth buffer with relative precision everywhere
    keeps the front one. Each quad is its own mesh, so that its float32 vertices stay local.
    Returns the scene and the quads as (depth, x0, x1, y0, y1) for the analytic oracle."""
    b = SceneBuilder("depth stack")
    quads = []
    for k, z in enumerate(PAIR_DEPTHS):
        x, y = (k - 2) * 0.42 * z, ((k % 2) - 0.5) * 0.3 * z  # each pair at its own angle from the axis
        for name, depth, half, colour in (("front", z, 0.12 * z, (0.8, 0.2, 0.2)), ("back", z * 1.002, 0.17 * z, (0.2, 0.2, 0.8))):
            m = b.material(f"{name}{k}", base_color=(*colour, 1.0), roughness=0.8)
            cx, cy = x * depth / z, y * depth / z
            b.add(m, shapes.quad((cx - half, cy - half, -depth), (2 * half, 0, 0), (0, 2 * half, 0)))
            quads.append((depth, cx - half, cx + half, cy - half, cy + half))
    b.light(type="directional", direction=(0.0, 0.0, -1.0), intensity=2.0)
    return b.build(), quads


DEPTH_CAMERA = Camera((0.0, 0.0, 0.0), (0.0, 0.0, -1.0), fov_y=90, near=1e-4, far=1e5)


def quad_stack_depth(quads, camera: Camera, size) -> np.ndarray:
    """The view depth each pixel centre sees, in float64, from ray-plane intersections (+inf where
    none): exact where Embree's float32 is not, for a scene spanning 0.01 to 50,000 units. The
    camera looks down -z from the origin."""
    from viewer.reference.raycast import camera_rays

    eye, dirs = camera_rays(camera, size)
    best = np.full(dirs.shape[:2], np.inf)
    for depth, x0, x1, y0, y1 in quads:
        t = depth / -dirs[..., 2]
        x, y = dirs[..., 0] * t, dirs[..., 1] * t
        inside = (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1) & (depth >= camera.near)
        best = np.where(inside & (depth < best), depth, best)
    return best


def _near_far(depth: str):
    def measure(session):
        sc, quads = _depth_stack()
        s = isolated(render__view="albedo", gbuffer__depth=depth)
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


DEGENERATE_OBJ = """# zero-area triangles, a NaN and a zero-length normal, faces without normals
v -1 0 -1
v 1 0 -1
v 1 0 1
v -1 0 1
v 0 0 0
v 0 0 0
v 0 1 -0.5
v 0.5 1 -0.5
vn 0 1 0
vn nan 0 0
vn 0 0 0
f 1//1 3//2 2//3
f 1//1 4//1 3//1
f 5//1 6//1 5//1
f 5 6 7
f 1 2 7
f 2 8 7
f 2 2 8
"""


def degenerate_gltf(path: Path) -> Path:
    """A glTF quad and a sliver: a NaN normal, a zero-length normal, a zero-area triangle and a
    triangle with a repeated corner, written by hand (trimesh's exporter would clean them)."""
    import base64
    import json

    pos = np.array([[-1, 0, -1], [1, 0, -1], [1, 0, 1], [-1, 0, 1], [0, 0.5, 0], [0.5, 0.5, 0]], np.float32)
    nrm = np.array([[0, 1, 0], [np.nan, 0, 0], [0, 0, 0], [0, 1, 0], [0, 1, 0], [0, 1, 0]], np.float32)
    idx = np.array([0, 2, 1, 0, 3, 2, 4, 4, 5, 4, 5, 4], np.uint32)  # two real, two degenerate
    blob = pos.tobytes() + nrm.tobytes() + idx.tobytes()
    tree = {
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1}, "indices": 2, "material": 0}]}],
        "materials": [{"pbrMetallicRoughness": {"baseColorFactor": [0.7, 0.6, 0.5, 1], "metallicFactor": 0}}],
        "buffers": [{"byteLength": len(blob), "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode()}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 72}, {"buffer": 0, "byteOffset": 72, "byteLength": 72},
                        {"buffer": 0, "byteOffset": 144, "byteLength": 48}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 6, "type": "VEC3", "min": [-1, 0, -1], "max": [1, 0.5, 1]},
                      {"bufferView": 1, "componentType": 5126, "count": 6, "type": "VEC3"},
                      {"bufferView": 2, "componentType": 5125, "count": 12, "type": "SCALAR"}],
    }
    path.write_text(json.dumps(tree))
    return path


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


def _hdr_scene(intensity: float) -> Scene:
    b = floor_and_box()
    black = b.material("black", base_color=(0.0, 0.0, 0.0, 1.0), roughness=0.3)
    glow = b.material("white glow", base_color=(1.0, 1.0, 1.0, 1.0), emissive=(1.0, 1.0, 1.0), emissive_strength=1.0)
    b.add(black, shapes.box((1.0, 1.0, 1.0)), transforms.translation((-1.6, 0.5, -5.0)))
    b.add(glow, shapes.sphere(0.4, 16, 8), transforms.translation((1.6, 0.5, -5.0)))
    b.light(type="directional", direction=(0.3, -1.0, -0.4), intensity=intensity)
    for k in range(8):  # overlapping: their sum exceeds fp16 at 1e6
        b.light(type="point", position=(-0.8 + 0.2 * k, 1.5, -4.0), intensity=intensity, range=6.0)
    sc = b.build()
    sc.ambient_intensity = 0.3 * intensity
    return sc


def _hdr(intensity: float):
    def measure(session):
        sc = _hdr_scene(intensity)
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
    Case("near_far_1e9", "near 1e-4, far 1e5 (reversed-Z float depth)", "pixels showing the wrong surface", 0.005,
         _near_far("reversed")),
    Case("near_far_1e9_d24", "near 1e-4, far 1e5 with 24-bit standard depth, for comparison", "pixels showing the wrong surface",
         float("inf"), _near_far("standard")),
    Case("far_from_origin", "a scene 1e5 from the origin", "max |moved - at origin| /255", 1, _far_from_origin),
    Case("tiny_scene", "a scene 2 mm across", "max |x 1e-3 - x 1| /255", 2, _scaled(1e-3)),
    Case("huge_scene", "a scene 20 km across", "max |x 1e4 - x 1| /255", 2, _scaled(1e4)),
    Case("degenerate_input", "zero-area triangles, NaN, zero and missing normals", "max |deferred - forward| /255", 1, _degenerate),
    Case("hdr_dim", "lights at 1e-6", "p99 relative HDR error vs float64 CPU", 0.02, _hdr(1e-6)),
    Case("hdr_bright", "lights at 1e6, overlapping", "p99 relative HDR error vs float64 CPU", 0.02, _hdr(1e6)),
    Case("size_1x1", "a 1 x 1 image", "max |deferred - forward| /255", 1, _size((1, 1))),
    Case("size_1x4096", "a 1 x 4096 image", "max |deferred - forward| /255", 1, _size((1, 4096))),
    Case("size_4096x1", "a 4096 x 1 image", "max |deferred - forward| /255", 1, _size((4096, 1))),
    Case("size_odd", "a 37 x 23 image", "max |deferred - forward| /255", 1, _size((37, 23))),
]
BY_NAME = {c.name: c for c in CASES}


def run_case(session: Session, case: Case) -> Result:
    t0 = time.perf_counter()
    error, frames, note = case.measure(session)
    bad = []
    for sc, cam, size in frames:
        bad += [t for t in nonfinite_targets(session, sc, cam, size) if t not in bad]
    return Result(case.name, case.what, case.metric, float(error), case.bound, bad, (time.perf_counter() - t0) * 1e3, note)


def run(names=None, log=progress) -> list[dict]:
    from viewer.render.context import create_headless_context

    ctx = create_headless_context()
    session = Session(ctx)
    rows = []
    try:
        for case in [BY_NAME[n] for n in names] if names else CASES:
            r = run_case(session, case)
            rows.append({"case": r.case, "what": r.what, "metric": r.metric, "error": r.error, "bound": r.bound,
                         "finite": not r.nonfinite, "nonfinite": ", ".join(r.nonfinite) or "-",
                         "ok": "yes" if r.ok else "NO", "ms": r.ms, "note": r.note})
            log(f"{r.case}: {r.error:.4g} (bound {r.bound:g}) {'ok' if r.ok else 'FAILED'}")
    finally:
        session.release()
        ctx.release()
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
        ax.set_xscale("log")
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
