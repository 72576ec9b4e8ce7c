"""The deferred path against the forward reference: same BRDF, same lights, every pixel shaded
by every light. Max difference <= 1/255 on the LDR image, also with the camera inside light
volumes and with volumes cut by the near plane."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import diff_image, save_failure, scene
from viewer.render.settings import without_filters
from viewer.scene.model import Camera, Light

SIZE = (192, 108)


def random_lights(n: int, bounds, seed: int, spot_share: float = 0.5) -> list[Light]:
    rng = np.random.default_rng(seed)
    lo, hi = (np.asarray(b, float) for b in bounds)
    lights = []
    for i in range(n):
        pos = lo + rng.random(3) * (hi - lo)
        color = tuple(0.3 + 0.7 * rng.random(3))
        radius = float(np.linalg.norm(hi - lo)) * (0.08 + 0.25 * rng.random())
        if rng.random() < spot_share:
            d = rng.normal(size=3)
            d[1] = -abs(d[1]) - 0.5
            d /= np.linalg.norm(d)
            outer = np.radians(15 + 60 * rng.random())  # includes spots wider than the cone limit
            lights.append(Light("spot", color, float(3 + 10 * rng.random()), tuple(pos), tuple(d), radius,
                                outer * 0.6, outer, f"s{i}"))
        else:
            lights.append(Light("point", color, float(2 + 6 * rng.random()), tuple(pos), range=radius, name=f"p{i}"))
    return lights


def compare(make_renderer, sc, camera, name: str, size=SIZE) -> int:
    r = make_renderer(size)
    s = without_filters()
    deferred = r.render(sc, camera, s).image()
    s.lighting.technique = "forward"
    forward = r.render(sc, camera, s).image()
    d = np.abs(deferred.astype(int) - forward.astype(int))
    if d.max() > 1:
        save_failure(f"dvf_{name}", deferred=deferred, forward=forward, diff=diff_image(deferred, forward))
    # The picture must contain lit content: a comparison of two black frames proves nothing.
    assert deferred.std() > 5.0
    return int(d.max())


def with_lights(base, lights):
    import copy

    sc = copy.copy(base)
    sc.lights = [l for l in base.lights if l.type == "directional"] + lights
    return sc


@pytest.mark.parametrize("count", [1, 16, 128])
def test_many_lights_match_forward(make_renderer, count):
    base = scene("demo:atrium")
    sc = with_lights(base, random_lights(count, base.bounds(), seed=count))
    assert compare(make_renderer, sc, None, f"atrium_{count}") <= 1


@pytest.mark.parametrize("demo", ["demo:atrium", "demo:cornell", "demo:spheres"])
def test_demo_rigs_match_forward(make_renderer, demo):
    assert compare(make_renderer, scene(demo), None, demo.split(":")[1]) <= 1


def test_camera_inside_several_volumes(make_renderer):
    base = scene("demo:cornell")
    eye = np.array([0.1, 1.0, 0.6])
    lights = [Light("point", (1, 0.8, 0.6), 1.5, tuple(eye + off), range=2.5, name=f"in{i}")
              for i, off in enumerate([(0.3, 0.2, 0.0), (-0.4, 0.1, -0.3), (0.0, -0.3, 0.2)])]
    lights.append(Light("spot", (0.6, 0.8, 1.0), 4.0, tuple(eye + (0, 0.2, 0.3)), (0, -0.3, -1), 3.0,
                        np.radians(20), np.radians(35), "spot_in"))
    sc = with_lights(base, lights)
    cam = Camera(tuple(eye), (0.0, 1.0, -1.0), fov_y=70.0, near=0.05, far=6.0)
    # The camera really is inside every volume.
    for light in lights:
        assert np.linalg.norm(np.asarray(light.position) - eye) < light.range
    assert compare(make_renderer, sc, cam, "inside") <= 1


def test_volumes_cut_by_near_and_far_planes(make_renderer):
    base = scene("demo:cornell")
    eye = np.array([0.0, 1.0, 0.8])
    cam = Camera(tuple(eye), (0.0, 1.0, -1.0), fov_y=60.0, near=0.3, far=1.9)
    # Each light's sphere straddles the near plane at z = 0.5, and reaches past far (z = -1.1).
    lights = [Light("point", (1, 1, 1), 2.0, (x, 1.0 + 0.2 * x, 0.45), range=1.7, name=f"near{i}")
              for i, x in enumerate((-0.5, 0.0, 0.5))]
    sc = with_lights(base, lights)
    assert compare(make_renderer, sc, cam, "near_far") <= 1


def test_light_volume_pass_really_lights(make_renderer):
    """Guard against a trivially equal pair: the volumes add visible light."""
    base = scene("demo:cornell")
    r = make_renderer(SIZE)
    s = without_filters()
    lit = r.render(base, None, s).image().astype(int)
    s.lighting.punctual = False
    unlit = r.render(base, None, s).image().astype(int)
    assert (lit - unlit).mean() > 10
