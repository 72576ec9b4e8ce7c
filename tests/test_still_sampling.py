"""Still frames sample what is sampled anew each frame (viewer bench converge measures it):
the environment's specular lobe by GGX importance sampling, converging to the Monte Carlo
integral instead of the split sum; GTAO's slice directions; the shadow kernel; a texture LOD bias
that follows the frames' supersampling. The first frame of a still image is the plain frame."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import scene
from viewer.bench.ao import ao_errors
from viewer.bench.converge import interior_pixels
from viewer.bench.ibl import environment_only, sphere_scene, surfaces_at
from viewer.bench.views import ao_camera
from viewer.reference.ao import reference_ao
from viewer.reference.ibl import reflected_radiance
from viewer.render.lighting.ao_params import ssao_radius
from viewer.render.settings import Settings
from viewer.scene.environment import frame_environment


@pytest.mark.parametrize("metallic,roughness", [(1.0, 0.3), (0.0, 0.5)])
def test_environment_light_converges_to_monte_carlo(make_renderer, metallic, roughness):
    """A sphere in the studio, still frames at the pixel centre: the first frame is the split
    sum; the mean of 32 frames of 8 GGX samples each is within 0.5x of its p90 error against a
    float64 Monte Carlo reference."""
    sc = sphere_scene((0.8, 0.8, 0.8), metallic, roughness)
    r = make_renderer((96, 96))
    s = environment_only("studio", ssao__enabled=False, render__refine_subpixel=False, render__refine_frames=32)
    radiance = frame_environment(sc, s).pixels.astype(np.float64)
    first = r.render(sc, None, s)
    ys, xs = interior_pixels(first, 32)
    p = surfaces_at(first, ys, xs)
    plain = first.target("hdr")[ys, xs, :3].astype(np.float64)
    truth = reflected_radiance(radiance, p["normal"], p["view"], p["base"], p["metallic"], p["roughness"], p["occlusion"],
                               samples=8192)
    hdr = [r.render(sc, None, s, refine=True).target("hdr")[ys, xs, :3].astype(np.float64) for _ in range(32)]
    p90 = lambda estimate: float(np.percentile((np.abs(estimate - truth) / np.maximum(truth, 1e-3)).max(axis=1), 90))
    split, sampled = p90(hdr[0]), p90(np.mean(hdr, axis=0))
    assert np.array_equal(hdr[0], plain)  # the first is the plain frame
    assert sampled <= 0.5 * split or sampled <= 0.01, (split, sampled)
    assert np.isfinite(hdr).all()


def test_ao_slices_turn_with_every_still_frame(make_renderer):
    """GTAO's slices and steps move to new offsets each still frame: the AO of two frames differs,
    the first is the plain frame's, and the mean of 16 frames is no further from the ray-traced AO
    than one frame (it averages over more directions than one frame's slices hold)."""
    sc = scene("demo:cornell")
    size = (160, 90)
    cam = ao_camera(sc, size[0] / size[1])
    s = Settings()
    s.ssao.resolution = "full"
    s.render.refine_subpixel = False  # the same pixels every frame: only the AO's samples move
    r = make_renderer(size)
    ao_name = r.plan(sc, s).resolve("ao")
    plain = r.render(sc, cam, s).target(ao_name).astype(np.float64)
    frames = [r.render(sc, cam, s, refine=True).target(ao_name).astype(np.float64) for _ in range(16)]
    assert np.array_equal(frames[0], plain) and np.abs(frames[1] - frames[0]).max() > 0.01
    ref = reference_ao(sc, cam, size, ssao_radius(sc, s), 128, progress=False).ao
    covered = r.render(sc, cam, s).target("vdepth") > 0
    one, mean = ao_errors(frames[0], ref, covered), ao_errors(np.mean(frames, axis=0), ref, covered)
    assert mean["mae"] <= one["mae"] * 1.001, (one, mean)


def test_shadow_kernel_turns_with_every_still_frame(make_renderer):
    """The PCF taps turn and shift each still frame: the key light's visibility changes only in
    the penumbrae (pixels fully lit or fully shadowed three pixels from any penumbra stay so, but
    for a thin caster's texel), and the first frame's is the plain frame's."""
    sc = scene("demo:atrium")
    s = Settings()
    s.render.view = "shadow"
    s.render.refine_subpixel = False
    r = make_renderer((160, 90))
    plain = r.render(sc, None, s).target("shadow_visibility").astype(np.float64)
    frames = [r.render(sc, None, s, refine=True).target("shadow_visibility").astype(np.float64) for _ in range(8)]
    assert np.array_equal(frames[0], plain)
    changed = np.abs(np.array(frames[1:]) - plain).max(axis=0) > 1e-3
    assert changed.sum() > 20
    hard = (plain <= 0.0) | (plain >= 1.0)
    from scipy import ndimage

    far_from_penumbra = ndimage.binary_erosion(hard, iterations=3)
    assert (changed & far_from_penumbra).sum() <= 0.005 * far_from_penumbra.sum()  # (a thin caster's texel or two)
