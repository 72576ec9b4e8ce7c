"""Loaders and the scene model (no GL): glTF and OBJ through trimesh, materials with glTF
defaults, textures, node transforms, and the repairs of bad vertex data."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import scene, shared_asset
from viewer.scene.geometry import build_mesh
from viewer.scene.loader import obj_absolute_indices


def test_cornell_obj_relative_indices_and_tabs():
    """The Cornell OBJ declares vertices object by object with relative indices and tabs;
    trimesh alone scrambles it (issue #2364). Its box spans about 2 m on each side."""
    sc = scene(str(shared_asset("CornellBox/CornellBox-Original.obj")))
    lo, hi = sc.bounds()
    assert np.allclose(lo, [-1.02, 0.0, -1.04], atol=1e-6) and np.allclose(hi, [1.0, 1.99, 0.99], atol=1e-6)
    assert sc.triangle_count == 36
    names = {m.name: m for m in sc.materials}
    assert names["leftWall"].base_color[:3] == pytest.approx((0.63, 0.065, 0.05))
    assert names["light"].emissive == pytest.approx((17.0, 17.0, 17.0))
    assert not sc.repairs.get("zero-area triangles dropped")


def test_obj_index_rewrite_keeps_meaning():
    text = "v 0 0 0\nv\t1 0 0\nv 0 1 0\nf -3 -2 -1\nv 5 5 5\nvt 0 0\nf 1/-1 2/1 -1/1\n"
    out = obj_absolute_indices(text)
    faces = [l for l in out.splitlines() if l.startswith("f")]
    assert faces == ["f 1 2 3", "f 1/1 2/1 4/1"]
    assert "v 1 0 0" in out  # the tab is normalised


def test_spot_binds_its_texture():
    sc = scene(str(shared_asset("Spot/spot_triangulated.obj")))
    mat = sc.materials[sc.meshes[0].material]
    assert mat.base_color_texture is not None and mat.base_color_texture.size == (1024, 1024)
    assert any("spot_texture.png" in w for w in sc.warnings)
    assert sc.meshes[0].has_uvs


def test_damaged_helmet_material_defaults_and_maps():
    sc = scene(str(shared_asset("DamagedHelmet/glTF-Binary/DamagedHelmet.glb")))
    m = sc.materials[sc.meshes[0].material]
    # metallicFactor and roughnessFactor are absent: glTF says 1.0 (the texture carries the values).
    assert m.metallic == 1.0 and m.roughness == 1.0
    for t in (m.base_color_texture, m.metallic_roughness_texture, m.normal_texture, m.occlusion_texture, m.emissive_texture):
        assert t is not None and t.size == (2048, 2048)
    assert m.is_emissive
    mesh = sc.meshes[0]
    assert np.allclose(np.linalg.norm(mesh.normals, axis=1), 1, atol=1e-5)
    assert np.allclose(np.linalg.norm(mesh.tangents[:, :3], axis=1), 1, atol=1e-5)
    assert set(np.unique(mesh.tangents[:, 3])) <= {-1.0, 1.0}


def test_alpha_modes_read():
    sc = scene(str(shared_asset("AlphaBlendModeTest/glTF-Binary/AlphaBlendModeTest.glb")))
    modes = {m.alpha_mode for m in sc.materials}
    assert modes == {"OPAQUE", "MASK", "BLEND"}
    cutoffs = sorted({round(m.alpha_cutoff, 2) for m in sc.materials if m.alpha_mode == "MASK"})
    assert 0.25 in cutoffs and 0.75 in cutoffs


def test_node_transforms_place_instances():
    """BoxTextured's node rotates the mesh -90 degrees about X: the box stays a unit cube."""
    sc = scene(str(shared_asset("BoxTextured/glTF/BoxTextured.gltf")))
    lo, hi = sc.bounds()
    assert np.allclose(hi - lo, 1.0, atol=1e-6)
    m = sc.instances[0].matrix
    assert np.allclose(m[:3, :3], [[1, 0, 0], [0, 0, 1], [0, -1, 0]], atol=1e-9)


def test_bunny_gets_normals_and_default_material():
    sc = scene(str(shared_asset("StanfordBunny/stanford-bunny.obj")))
    assert sc.repairs.get("meshes without normals (generated)") == 1
    assert sc.triangle_count == 69451
    assert sc.materials[0].base_color[:3] == (0.8, 0.8, 0.8)


def test_build_mesh_repairs_degenerate_input():
    p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [2, 2, 0], [np.nan, 0, 0]], float)
    f = np.array([[0, 1, 2], [1, 3, 2], [0, 0, 1], [0, 1, 4], [1, 2, 5], [0, 1, 9]])
    # (0,1,4) is not degenerate: its corners are not collinear. (0,0,1) is zero-area.
    n = np.array([[0, 0, 1], [0, 0, 0], [np.nan, 0, 0], [0, 0, 2], [0, 0, 1], [0, 0, 1]], float)
    from collections import Counter

    rep = Counter()
    m = build_mesh("t", p, f, n, None, None, 0, rep)
    assert rep["zero-area triangles dropped"] == 1
    assert rep["non-finite triangles dropped"] == 1
    assert rep["out-of-range triangles dropped"] == 1
    assert rep["zero-length or NaN normals replaced"] == 2
    assert m.triangle_count == 3
    assert np.all(np.isfinite(m.normals)) and np.allclose(np.linalg.norm(m.normals, axis=1), 1)
    assert np.all(np.isfinite(m.positions)) and np.all(np.isfinite(m.tangents))


def test_tangents_follow_uv_directions():
    """On a quad whose u runs along +X and v along +Y, the tangent is +X with sign +1;
    mirroring u flips the tangent, as a normal map needs."""
    p = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    f = np.array([[0, 1, 2], [0, 2, 3]])
    uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    m = build_mesh("q", p, f, None, uv)
    assert np.allclose(m.tangents, [[1, 0, 0, 1]] * 4, atol=1e-6)
    m2 = build_mesh("q", p, f, None, uv * [-1, 1])
    assert np.allclose(m2.tangents[:, :3], [[-1, 0, 0]] * 4, atol=1e-6)
    assert np.all(m2.tangents[:, 3] == -1)


def test_demos_are_deterministic_and_complete():
    from viewer.scene import load_scene

    a, b = load_scene("demo:atrium"), load_scene("demo:atrium")
    assert a.triangle_count == b.triangle_count > 20000
    assert all(np.array_equal(x.positions, y.positions) for x, y in zip(a.meshes, b.meshes))
    types = {l.type for l in a.lights}
    assert types == {"point", "spot", "directional"}
    assert any(m.double_sided for m in a.materials)  # the cloth
    assert any(m.is_emissive for m in a.materials)
    sp = scene("demo:spheres")
    grid = [m for m in sp.materials if m.name.startswith("m")]
    assert len(grid) == 25
    assert {m.metallic for m in grid} == {0.0, 0.25, 0.5, 0.75, 1.0}
