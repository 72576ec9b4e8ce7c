"""Instanced draws (viewer/render/gpu/gpu_scene.py): one draw call per mesh and handedness whatever
the node count, instances outside the view culled on the CPU, mirrored instances drawn the right
way round, and the same picture as drawing each instance on its own (the ray-cast oracle)."""

from __future__ import annotations

import numpy as np

from conftest import scene
from viewer.reference.raycast import raycast_gbuffer
from viewer.render.gpu.export import gbuffer_arrays
from viewer.render.gpu.gpu_scene import InstanceTable
from viewer.render.settings import Settings
from viewer.scene import shapes, transforms
from viewer.scene.geometry import build_mesh
from viewer.scene.model import Camera, Instance, Material, Scene


def albedo_settings() -> Settings:
    s = Settings()
    s.render.view = "albedo"
    s.materials.normal_maps = False
    return s


def test_thousands_of_instances_are_two_draw_calls(make_renderer):
    sc = scene("demo:instances?n=2500")
    frame = make_renderer((96, 54)).render(sc, None, albedo_settings())
    assert len(sc.instances) == 2501
    assert frame.stats["gbuffer_draws"] == 2  # the blocks, the ground
    covered = frame.target("vdepth") > 0
    assert covered.mean() > 0.3


def test_instances_match_the_ray_cast_oracle(make_renderer):
    """Every instance where the oracle (each instance baked into one triangle soup) sees it."""
    sc = scene("demo:instances?n=100")
    cam = Camera((3.0, 4.0, 9.0), (0.0, 0.0, 0.0), fov_y=45, near=0.1, far=60)
    g = gbuffer_arrays(make_renderer((128, 72)).render(sc, cam, albedo_settings()))
    ref = raycast_gbuffer(sc, cam, (128, 72))
    assert (np.isfinite(g["depth"]) != ref["hit"]).mean() < 0.01
    both = np.isfinite(g["depth"]) & ref["hit"]
    rel = np.abs(g["depth"][both] - ref["depth"][both]) / ref["depth"][both]
    assert np.percentile(rel, 99) < 1e-3


def test_culling_drops_only_what_is_out_of_view(make_renderer):
    """A camera that sees a corner of the field: most instances are culled, and the picture is
    that of the scene without them."""
    sc = scene("demo:instances?n=400")
    cam = Camera((-9.0, 1.5, -9.0), (-9.0, 0.3, -6.0), fov_y=40, near=0.1, far=30)
    r = make_renderer((96, 54))
    frame = r.render(sc, cam, albedo_settings())
    table = InstanceTable(r._gpu, frame.camera, sc.pose(0.0), None)
    assert 0 < table.visible.sum() < 0.5 * len(sc.instances)
    kept = Scene("kept", sc.meshes, sc.materials, [i for i, v in zip(sc.instances, table.visible) if v], sc.lights)
    alone = make_renderer((96, 54)).render(kept, cam, albedo_settings())
    assert np.array_equal(frame.target("albedo"), alone.target("albedo"))
    assert np.array_equal(frame.target("vdepth"), alone.target("vdepth"))


def test_mirrored_instances_face_the_camera(make_renderer):
    """A box placed with a negative scale is drawn as its mirror image, front faces out (the
    draw flips the winding for the mirrored group)."""
    p, n, uv, f = shapes.box((1.0, 1.0, 1.0))
    mesh = build_mesh("box", p, f, n, uv)
    left = transforms.translation((-1.2, 0, 0))
    right = transforms.translation((1.2, 0, 0)) @ transforms.scaling((-1.0, 1.0, 1.0))
    sc = Scene("mirrored", [mesh], [Material()], [Instance(0, left), Instance(0, right)])
    cam = Camera((0.0, 1.5, 5.0), (0.0, 0.0, 0.0), fov_y=45, near=0.1, far=20)
    frame = make_renderer((128, 72)).render(sc, cam, albedo_settings())
    assert frame.stats["gbuffer_draws"] == 2  # one per handedness
    g = gbuffer_arrays(frame)
    ref = raycast_gbuffer(sc, cam, (128, 72))
    assert (np.isfinite(g["depth"]) != ref["hit"]).mean() < 0.01
    both = np.isfinite(g["depth"]) & ref["hit"]
    cos = np.sum(g["normal"][both] * ref["normal"][both], axis=-1)
    assert np.percentile(np.degrees(np.arccos(np.clip(cos, -1, 1))), 99) < 0.5


def test_the_instance_table_holds_what_the_shader_reads(make_renderer):
    """Per instance: model matrix (camera-relative) and previous model, column-major (the shader derives the normal matrix)."""
    sc = scene("demo:cornell")
    r = make_renderer((64, 36))
    frame = r.render(sc, None, Settings())
    pose = sc.pose(0.0)
    moved = sc.pose(0.0).matrices[:1] + tuple(transforms.translation((0, 0.5, 0)) @ m for m in pose.matrices[1:])
    t = InstanceTable(r._gpu, frame.camera, pose, type(pose)(0.0, moved))
    for k in range(len(sc.instances)):
        model = frame.camera.relative(pose.matrices[k])
        assert np.allclose(t.rows[k, 0:16].reshape(4, 4).T, model, atol=1e-6)
        assert np.allclose(t.rows[k, 16:32].reshape(4, 4).T, frame.camera.relative(moved[k]), atol=1e-6)


def test_a_still_view_reuses_its_instance_table_and_a_change_rebuilds_it(make_renderer):
    """The table (culling, order, rows) is built once per camera and pose: drawing the same view
    again reuses it, and moving the camera or an instance builds a new one whose picture is a
    fresh renderer's."""
    sc = scene("demo:instances?n=400")
    a = Camera((3.0, 4.0, 9.0), (0.0, 0.0, 0.0), fov_y=45, near=0.1, far=60)
    b = Camera((-9.0, 1.5, -9.0), (-9.0, 0.3, -6.0), fov_y=40, near=0.1, far=30)
    r = make_renderer((96, 54))
    r.render(sc, a, albedo_settings())
    gpu = r._gpu
    first = gpu.instance_table(r.render(sc, a, albedo_settings()).camera, sc.pose(0.0), None)
    again = r.render(sc, a, albedo_settings())
    assert gpu.instance_table(again.camera, sc.pose(0.0), None) is first  # same camera, same pose
    still_depth = again.target("vdepth").copy()
    for cam in (b, a):  # away and back: each picture as a renderer that never drew the other
        got = r.render(sc, cam, albedo_settings())
        fresh = make_renderer((96, 54)).render(sc, cam, albedo_settings())
        assert np.array_equal(got.target("albedo"), fresh.target("albedo"))
        assert np.array_equal(got.target("vdepth"), fresh.target("vdepth"))
    lifted = Scene("lifted", sc.meshes, sc.materials,
                   [Instance(i.mesh, transforms.translation((0, 0.5, 0)) @ i.matrix) for i in sc.instances], sc.lights)
    moved = r.render(lifted, a, albedo_settings())
    assert np.array_equal(moved.target("vdepth"), make_renderer((96, 54)).render(lifted, a, albedo_settings()).target("vdepth"))
    assert not np.array_equal(moved.target("vdepth"), still_depth)


def test_a_static_scene_poses_share_one_matrix_tuple():
    """Static poses hand the renderer the same tuple every frame (recognised by identity, not by
    comparing every matrix); a new instance list gives a new one."""
    sc = scene("demo:instances?n=100")
    assert sc.pose(0.0).matrices is sc.pose(1.0).matrices
    before = sc.pose(0.0).matrices
    sc.instances = sc.instances[:-1]
    assert sc.pose(0.0).matrices is not before and len(sc.pose(0.0).matrices) == len(before) - 1


def test_a_matrix_assigned_anew_moves_the_instance(make_renderer):
    """The shared rest tuple follows the instances' matrices by identity: assigning a new matrix
    to an instance between frames moves it in the next one."""
    sc = scene("demo:instances?n=100")
    cam = Camera((3.0, 4.0, 9.0), (0.0, 0.0, 0.0), fov_y=45, near=0.1, far=60)
    r = make_renderer((96, 54))
    before = r.render(sc, cam, albedo_settings()).target("vdepth").copy()
    for inst in sc.instances:
        inst.matrix = transforms.translation((0, 0.5, 0)) @ inst.matrix
    after = r.render(sc, cam, albedo_settings()).target("vdepth")
    assert not np.array_equal(before, after)
    assert np.array_equal(after, make_renderer((96, 54)).render(sc, cam, albedo_settings()).target("vdepth"))
