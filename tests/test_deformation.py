"""Skins, morph targets and node animation against a float64 CPU evaluation of the glTF spec
(viewer/reference/gltf_eval.py), ray-cast like the other G-buffer oracles: at times inside each
clip, position p99 <= 1e-3 x depth, coverage disagreeing on <= 1 % of covered pixels, normal
p99 <= 0.25 degrees (0.015 measured: the octahedral encoding's step; normals left unnormalised after
deformation were 0.7-2 degrees off). The project's own files run everywhere; the Khronos samples where
../shared is. Deferred shading equals the forward renderer within 1/255 on them, and the
velocity target follows skinned and morphed motion."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import ndimage

import codec_files
from conftest import diff_image, save_failure, shared_asset
from viewer.reference.gltf_eval import GltfEvaluation
from viewer.reference.raycast import raycast_gbuffer
from viewer.render.gpu.export import gbuffer_arrays
from viewer.render.settings import Settings, without_filters
from viewer.scene import gltf_builder, load_scene
from viewer.scene.model import Camera

SIZE = (200, 150)
NORMAL_P99_DEG = 0.25
OWN = {
    "skinned_tube": lambda: gltf_builder.skinned_tube(),
    "skinned_tube_two_sets": lambda: gltf_builder.skinned_tube(two_sets=True),
    "skinned_tube_no_inverse_binds": lambda: gltf_builder.skinned_tube(inverse_binds=False),
    # Joint matrices with scale: normals left unnormalised after skinning were 5-7 degrees off at p99.
    "skinned_tube_scaled_joints": lambda: gltf_builder.skinned_tube(scaled_joints=True),
    # Compressed as tools ship them (tests/codec_files.py): the reference decodes them too.
    "skinned_tube_draco": lambda: codec_files.draco(gltf_builder.skinned_tube(scaled_joints=True)),
    "skinned_tube_meshopt": lambda: codec_files.meshopt(gltf_builder.skinned_tube(scaled_joints=True),
                                                        "KHR_meshopt_compression"),
    "morphed_grid": lambda: gltf_builder.morphed_grid(),
    "morphed_grid_flat": lambda: gltf_builder.morphed_grid(normals=False),
}
KHRONOS = {
    "CesiumMan": "CesiumMan/glTF-Binary/CesiumMan.glb",
    "RiggedSimple": "RiggedSimple/glTF-Binary/RiggedSimple.glb",
    "RiggedFigure": "RiggedFigure/glTF-Binary/RiggedFigure.glb",
    "AnimatedMorphCube": "AnimatedMorphCube/glTF-Binary/AnimatedMorphCube.glb",
    "SimpleMorph": "SimpleMorph/glTF-Embedded/SimpleMorph.gltf",
    "BoxAnimated": "BoxAnimated/glTF-Binary/BoxAnimated.glb",
}


def scene_file(name, tmp_path):
    if name in OWN:
        path = tmp_path / f"{name}.gltf"
        path.write_text(json.dumps(OWN[name]()))
        return path
    return shared_asset(KHRONOS[name])


def oracle(make_renderer, path, t):
    sc = load_scene(str(path))
    camera = Camera.framing(sc.clip_bounds(), direction=(0.6, 0.45, 1.0), aspect=SIZE[0] / SIZE[1])
    s = Settings()
    s.render.view = "albedo"  # the G-buffer alone
    s.materials.normal_maps = False  # the oracle interpolates vertex normals
    raster = gbuffer_arrays(make_renderer(SIZE).render(sc, camera, s, time=t))
    ref = raycast_gbuffer(sc, camera, SIZE, world=GltfEvaluation(path).world_mesh(t))
    r_hit, o_hit = np.isfinite(raster["depth"]), ref["hit"]
    silhouette = ndimage.binary_dilation(o_hit != ndimage.binary_erosion(o_hit), iterations=2)
    inner = r_hit & o_hit & ~silhouette
    cos = np.clip(np.sum(raster["normal"][inner] * ref["normal"][inner], axis=-1), -1, 1)
    pos = np.linalg.norm(raster["position"][inner] - ref["position"][inner], axis=-1) / ref["depth"][inner]
    return {"pos_p99": float(np.percentile(pos, 99)), "angle_p99": float(np.percentile(np.degrees(np.arccos(cos)), 99)),
            "coverage": float((r_hit != o_hit).sum() / max(o_hit.sum(), 1)), "covered": int(o_hit.sum()),
            "raster": raster, "ref": ref}


@pytest.mark.parametrize("name", list(OWN) + list(KHRONOS))
def test_deformed_gbuffer_matches_the_spec(make_renderer, tmp_path, name):
    path = scene_file(name, tmp_path)
    duration = GltfEvaluation(path).duration()
    assert duration > 0
    for t in (0.31 * duration, 0.77 * duration):
        e = oracle(make_renderer, path, t)
        if e["pos_p99"] > 1e-3 or e["angle_p99"] > NORMAL_P99_DEG or e["coverage"] > 0.01:
            cov = np.zeros(SIZE[::-1] + (3,), np.uint8)
            cov[..., 0] = np.isfinite(e["raster"]["depth"]) * 255
            cov[..., 1] = e["ref"]["hit"] * 255
            save_failure(f"deform_{name}_{t:.2f}", coverage=cov)
        assert e["covered"] > 300, "the model must fill part of the picture"
        assert e["pos_p99"] <= 1e-3, (name, t, e["pos_p99"])
        assert e["angle_p99"] <= NORMAL_P99_DEG, (name, t, e["angle_p99"])
        assert e["coverage"] <= 0.01, (name, t, e["coverage"])


def test_the_oracle_sees_the_deformation(make_renderer, tmp_path):
    """The evaluation must disagree with a render of the wrong pose: a bent tube is not the
    straight one, or the test above could not fail."""
    path = scene_file("skinned_tube", tmp_path)
    sc = load_scene(str(path))
    camera = Camera.framing(sc.clip_bounds(), direction=(0.6, 0.45, 1.0), aspect=SIZE[0] / SIZE[1])
    raster = gbuffer_arrays(make_renderer(SIZE).render(sc, camera, Settings(), time=0.0))
    ref = raycast_gbuffer(sc, camera, SIZE, world=GltfEvaluation(path).world_mesh(1.0))
    assert (np.isfinite(raster["depth"]) != ref["hit"]).sum() > 0.2 * ref["hit"].sum()


@pytest.mark.parametrize("name", ["skinned_tube_two_sets", "morphed_grid", "morphed_grid_flat", "CesiumMan",
                                  "AnimatedMorphCube"])
def test_deferred_equals_forward_on_deformed_meshes(make_renderer, tmp_path, name):
    sc = load_scene(str(scene_file(name, tmp_path)))
    camera = Camera.framing(sc.clip_bounds(), direction=(0.6, 0.45, 1.0), aspect=192 / 108)
    t = 0.4 * sc.node_graph.duration
    r = make_renderer((192, 108))
    s = without_filters()
    deferred = r.render(sc, camera, s, time=t).image()
    s.lighting.technique = "forward"
    forward = r.render(sc, camera, s, time=t).image()
    d = np.abs(deferred.astype(int) - forward.astype(int))
    if d.max() > 1:
        save_failure(f"dvf_{name}", deferred=deferred, forward=forward, diff=diff_image(deferred, forward))
    assert deferred.std() > 5.0
    assert d.max() <= 1


def test_velocity_follows_skinned_motion_and_a_paused_pose_has_none(make_renderer, tmp_path):
    """The tube's tip swings: velocity there matches the CPU projection of the tip's motion
    between the two frames; the same time twice (a paused animation) plans no velocity."""
    path = scene_file("skinned_tube", tmp_path)
    sc = load_scene(str(path))
    camera = Camera.framing(sc.clip_bounds(), direction=(0.0, 0.0, 1.0), aspect=SIZE[0] / SIZE[1])
    r = make_renderer(SIZE)
    s = Settings()
    s.render.view = "velocity"
    r.render(sc, camera, s, time=0.5)
    frame = r.render(sc, camera, s, time=0.55)
    assert frame.plan.step("gbuffer").runs and "velocity" in frame.plan.targets
    velocity = frame.target("velocity")
    ev = GltfEvaluation(path)
    # The tip ring's centre, projected at both times with the frame's own matrices.
    tip = lambda t: ev.primitives(t)[0].positions[-12:].mean(axis=0)
    fc = frame.camera

    def pixel(p):
        c = fc.view_proj_rel @ np.append(p - fc.position, 1.0)
        return (c[:2] / c[3] * 0.5 + 0.5) * np.array(SIZE)

    want = pixel(tip(0.55)) - pixel(tip(0.5))
    x, y = np.floor(pixel(tip(0.55))).astype(int)
    row = SIZE[1] - 1 - y  # targets read back with row 0 at the top; GL's y runs up
    got = velocity[row - 1:row + 2, x - 1:x + 2].reshape(-1, 2).astype(np.float64)
    got = got[np.argmin(np.linalg.norm(got - want, axis=1))]
    assert np.linalg.norm(want) > 1.0, "the tip must move more than a pixel"
    assert np.linalg.norm(got - want) < 0.25 * np.linalg.norm(want), (got, want)
    s.render.view = "final"
    playing = r.render(sc, camera, s, time=0.6)
    assert playing.plan.step("motion_blur").runs and "velocity" in playing.plan.targets
    paused = r.render(sc, camera, s, time=0.6)
    assert "velocity" not in paused.plan.targets, "a paused skinned scene needs no velocity target"
    assert not paused.plan.step("motion_blur").runs
    assert "nothing moved since the previous frame" in paused.plan.step("motion_blur").detail
    first = make_renderer(SIZE).render(sc, camera, s, time=0.6)  # one frame, no shutter: no motion to blur
    assert not first.plan.step("motion_blur").runs and "velocity" not in first.plan.targets
