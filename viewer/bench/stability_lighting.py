"""The hard cases of shadows and image-based lighting (listed in viewer/bench/stability.py).

Shadows are judged against ray-traced shadows (viewer/reference/shadows.py): the share of light-
facing pixels, at least 2 px from a reference shadow edge, whose state differs. Environments are
judged against the white furnace (radiance 1 everywhere must come back as 1) and the float64
Monte Carlo reference (viewer/reference/ibl.py) where it is not noisier than what it judges.
"""

from __future__ import annotations

import tempfile
from functools import lru_cache
from pathlib import Path

import numpy as np

from viewer.bench.stability_checks import SIZE
from viewer.bench.stability_scenes import floor_and_box, framed, transformed
from viewer.render.settings import Settings
from viewer.scene import shapes
from viewer.scene.demos import SceneBuilder, load_demo
from viewer.scene.environment import write_file
from viewer.scene.model import Camera

@lru_cache(maxsize=1)
def _env_dir() -> Path:
    """A folder for the cases' environment files, made when a case first needs one (not on import)."""
    return Path(tempfile.mkdtemp(prefix="viewer-env-"))


def _hdr_file(name: str, pixels: np.ndarray) -> str:
    path = _env_dir() / f"{name}.hdr"
    return str(path) if path.exists() else write_file(path, pixels)


def shadow_error(session, scene, camera, size=SIZE, **changes) -> tuple[float, str]:
    """(share of wrong interior receiver pixels, a note with the edge share)."""
    from viewer.reference.shadows import compare, reference_shadows

    s = Settings()
    s.render.view = "shadow"
    for key, value in changes.items():
        group, leaf = key.split("__")
        setattr(getattr(s, group), leaf, value)
    frame = session.render(scene, camera, s, size)
    lights = [l for l in scene.lights_at(0.0) if l.type == "directional" and l.intensity > 0]
    key = max(lights, key=lambda l: max(l.color) * l.intensity)
    ref = reference_shadows(scene, camera, size, key.direction)
    c = compare(frame.target("shadow_visibility"), ref, frame.target("vdepth"))
    return c["wrong_interior"], (f"{c['interior_pixels']} interior px; wrong near edges {c['wrong_edges']:.2%}"
                                 f" of {c['edge_pixels']}")


def _box_on_floor(direction):
    b = floor_and_box()
    b.light(type="directional", direction=direction, intensity=3.0, name="sun")
    return b.build()


def shadow_grazing(session):
    """Light 2 degrees above the floor: acne (the lit floor shadowing itself) and peter-panning
    (the box's shadow leaving its base) both show as wrong interior pixels."""
    sc = _box_on_floor((0.3, -np.tan(np.radians(2.0)), -1.0))
    cam = Camera((0.0, 2.0, 2.0), (0.0, 0.3, -6.0), fov_y=50, near=0.05, far=120)
    err, note = shadow_error(session, sc, cam)
    return err, [(sc, cam, SIZE)], note


def shadow_light_along_view(session):
    """The camera looks exactly along the light: every visible surface is lit, shadows hide
    behind what casts them."""
    along = np.array([0.4, -1.0, -0.6])
    sc = _box_on_floor(tuple(along))
    target = np.array([0.0, 0.0, -6.0])
    cam = Camera(tuple(target - along / np.linalg.norm(along) * 8.0), tuple(target), fov_y=50, near=0.1, far=50)
    err, note = shadow_error(session, sc, cam)
    return err, [(sc, cam, SIZE)], note


def shadow_far_and_huge(session):
    """demo:spheres x 1e4 and 1e5 from the origin (camera-relative cascades keep the precision)."""
    base = load_demo("demo:spheres?lights=0")
    sc = transformed(base, 1e4, (1e5, -1e5, 1e5))
    cam = framed(sc)
    err, note = shadow_error(session, sc, cam)
    return err, [(sc, cam, SIZE)], note


def _sphere(rough: float, metallic: float = 0.0):
    b = SceneBuilder("env sphere")
    m = b.material("ball", base_color=(0.9, 0.9, 0.9, 1.0), roughness=rough, metallic=metallic)
    b.add(m, shapes.sphere(1.0, 64, 32))
    sc = b.build()
    sc.lights = []
    return sc, Camera((0.0, 0.0, 3.2), (0.0, 0.0, 0.0), fov_y=45.0, near=0.1, far=10.0)


def environment_sun(session):
    """An environment with one texel 1e5 times brighter than the rest: no NaN, and no fireflies.
    A firefly is a pixel far brighter than its neighbourhood: the metric is the largest ratio of
    a pixel's luminance to the median of its 3 x 3 neighbourhood, over spheres of roughness 0.6
    (dielectric) and 0.3 (metal) -- a smooth highlight stays near 1."""
    from scipy import ndimage

    from viewer.bench.ibl import environment_only

    pixels = np.full((128, 256, 3), 0.5, np.float32)
    pixels[30, 90] = 5e4  # a sun 1e5 x the sky
    path = _hdr_file("sun", pixels)
    worst, notes, frames = 0.0, [], []
    for rough, metal in ((0.6, 0.0), (0.3, 1.0)):
        sc, cam = _sphere(rough, metal)
        frame = session.render(sc, cam, environment_only(path), (96, 96))
        lum = frame.target("hdr")[..., :3].astype(np.float64) @ np.array([0.2126, 0.7152, 0.0722])
        inside = ndimage.binary_erosion(frame.target("vdepth") > 0, iterations=3)
        ratio = lum / np.maximum(ndimage.median_filter(lum, size=3), 1e-30)
        r = float(ratio[inside].max())
        worst = max(worst, r)
        notes.append(f"roughness {rough} metallic {metal}: peak {lum[inside].max():.3g}, ratio {r:.2f}")
        frames.append((sc, cam, (96, 96), {"lighting__environment": path}))
    return worst, frames, "; ".join(notes)


def _furnace(session, path: str) -> float:
    """Max |radiance - 1| over a white rough dielectric and a white metal in `path` (radiance 1)."""
    from viewer.bench.ibl import environment_only

    worst = 0.0
    for rough, metal in ((1.0, 0.0), (0.5, 1.0)):
        sc, cam = _sphere(rough, metal)
        sc.materials[0].base_color = (1.0, 1.0, 1.0, 1.0)
        frame = session.render(sc, cam, environment_only(path), (64, 64))
        hdr = frame.target("hdr")[..., :3][frame.target("vdepth") > 0]
        worst = max(worst, float(np.abs(hdr - 1.0).max()))
    return worst


def environment_1x1(session):
    path = _hdr_file("one", np.ones((1, 1, 3), np.float32))
    sc, cam = _sphere(0.5)
    return _furnace(session, path), [(sc, cam, (64, 64), {"lighting__environment": path})], "a 1 x 1 map of radiance 1"


def environment_npot(session):
    path = _hdr_file("npot", np.ones((13, 37, 3), np.float32))
    sc, cam = _sphere(0.5)
    return _furnace(session, path), [(sc, cam, (64, 64), {"lighting__environment": path})], "a 37 x 13 map of radiance 1"


def cases(Case) -> list:
    return [
        Case("shadow_grazing", "a light 2 degrees above the receiver: acne, peter-panning", "wrong shadow state, interior", 0.01,
             shadow_grazing),
        Case("shadow_light_along_view", "the camera looks along the light", "wrong shadow state, interior", 0.01,
             shadow_light_along_view),
        Case("shadow_far_huge", "shadows 1e5 from the origin, x 1e4 in size", "wrong shadow state, interior", 0.01,
             shadow_far_and_huge),
        Case("environment_sun", "an environment texel 1e5 x brighter than the rest", "max pixel / 3x3 median", 2.0,
             environment_sun),
        Case("environment_1x1", "a 1 x 1 environment", "white furnace max |x - 1|", 0.02, environment_1x1),
        Case("environment_npot", "a 37 x 13 environment", "white furnace max |x - 1|", 0.02, environment_npot),
    ]
