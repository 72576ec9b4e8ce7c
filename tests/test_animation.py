"""glTF node animation against the file's own keyframes, read here independently of the loader,
and interpolation against the spec (slerp checked with scipy's Slerp, cubic splines with the
spec's Hermite formula written out in the test)."""

from __future__ import annotations

import json
import struct

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from conftest import scene, shared_asset
from viewer.render.settings import Settings
from viewer.scene.animation import Sampler


def read_glb(path):
    """Minimal GLB reader: (json, {accessor index: float array})."""
    data = path.read_bytes()
    n = struct.unpack_from("<I", data, 12)[0]
    tree = json.loads(data[20:20 + n])
    off = 20 + n
    bn = struct.unpack_from("<I", data, off)[0]
    blob = data[off + 8: off + 8 + bn]
    comps = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}
    out = {}
    for i, a in enumerate(tree["accessors"]):
        if a["componentType"] != 5126:
            continue
        v = tree["bufferViews"][a["bufferView"]]
        start = v.get("byteOffset", 0) + a.get("byteOffset", 0)
        out[i] = np.frombuffer(blob, "<f4", a["count"] * comps[a["type"]], start).reshape(a["count"], -1).astype(float)
    return tree, out


def box_animated():
    path = shared_asset("BoxAnimated/glTF-Binary/BoxAnimated.glb")
    return scene(str(path)), read_glb(path)


def test_keyframes_are_hit_exactly():
    sc, (tree, acc) = box_animated()
    graph = sc.node_graph
    for ch in tree["animations"][0]["channels"]:
        s = tree["animations"][0]["samplers"][ch["sampler"]]
        times, values = acc[s["input"]][:, 0], acc[s["output"]]
        node, path = ch["target"]["node"], ch["target"]["path"]
        for t, v in zip(times, values):
            local = graph.local(node, float(t))
            if path == "translation":
                assert np.allclose(local[:3, 3], v, atol=1e-6)
            else:
                want = Rotation.from_quat(v).as_matrix()
                assert np.allclose(local[:3, :3], want, atol=1e-6)


def test_rotation_between_keys_is_slerp():
    sc, (tree, acc) = box_animated()
    ch = next(c for c in tree["animations"][0]["channels"] if c["target"]["path"] == "rotation")
    s = tree["animations"][0]["samplers"][ch["sampler"]]
    times, quats = acc[s["input"]][:, 0], acc[s["output"]]
    q = quats.copy()
    if np.dot(q[0], q[1]) < 0:  # the spec's shortest path
        q[1] = -q[1]
    slerp = Slerp(times, Rotation.from_quat(q))
    for t in np.linspace(times[0], times[-1], 7):
        got = sc.node_graph.local(ch["target"]["node"], float(t))[:3, :3]
        assert np.allclose(got, slerp([t]).as_matrix()[0], atol=1e-6), t


def test_translation_between_keys_is_linear_and_clamped():
    sc, (tree, acc) = box_animated()
    ch = next(c for c in tree["animations"][0]["channels"] if c["target"]["path"] == "translation")
    s = tree["animations"][0]["samplers"][ch["sampler"]]
    times, values = acc[s["input"]][:, 0], acc[s["output"]]
    node = ch["target"]["node"]
    for t in (-1.0, 0.3, 1.7, 2.9, 99.0):
        want = np.array([np.interp(t, times, values[:, k]) for k in range(3)])
        assert np.allclose(sc.node_graph.local(node, t)[:3, 3], want, atol=1e-6)


def test_instance_follows_the_node_hierarchy():
    """The inner box (node 2 under 1 under 0) is placed by T0(t) R0 * M1 * R2(t)."""
    sc, _ = box_animated()
    g = sc.node_graph
    inst = next(i for i in sc.instances if i.gltf_node == 2)
    for t in (0.0, 1.8, 3.0):
        world = g.local(0, t) @ g.local(1, t) @ g.local(2, t)
        got = sc.pose(t).matrices[sc.instances.index(inst)]
        assert np.allclose(got, world @ inst.offset, atol=1e-9)
    k = sc.instances.index(inst)
    assert not np.allclose(sc.pose(0.0).matrices[k], sc.pose(2.0).matrices[k])


def test_step_holds_and_cubic_follows_hermite():
    times = np.array([0.0, 2.0])
    step = Sampler(times, np.array([[0.0, 0, 0], [4.0, 0, 0]]), "STEP")
    assert step(1.99)[0] == 0.0 and step(2.0)[0] == 4.0
    # CUBICSPLINE: per key (in-tangent, value, out-tangent).
    vals = np.array([[0, 0, 0], [1, 2, 3], [5, 0, 0],   # key 0: a0, v0, b0
                     [-2, 0, 0], [4, 1, 0], [0, 0, 0]], float)  # key 1: a1, v1, b1
    cubic = Sampler(times, vals, "CUBICSPLINE")
    assert np.allclose(cubic(0.0), [1, 2, 3]) and np.allclose(cubic(2.0), [4, 1, 0])
    u, dt = 0.25, 2.0
    p0, m0, p1, m1 = vals[1], dt * vals[2], vals[4], dt * vals[3]
    want = (2 * u**3 - 3 * u**2 + 1) * p0 + (u**3 - 2 * u**2 + u) * m0 + (-2 * u**3 + 3 * u**2) * p1 + (u**3 - u**2) * m1
    assert np.allclose(cubic(0.5), want)
    qv = np.array([[0, 0, 0, 0], [0, 0, 0, 1], [0, 0, 0, 0], [0, 0, 0, 0], [0, 0.7071, 0, 0.7071], [0, 0, 0, 0]], float)
    assert np.isclose(np.linalg.norm(Sampler(times, qv, "CUBICSPLINE")(1.0, is_rotation=True)), 1.0)


def test_animated_cube_turns():
    path = shared_asset("AnimatedCube/glTF/AnimatedCube.gltf")
    sc = scene(str(path))
    assert sc.animated and sc.node_graph.duration == pytest.approx(2.0)
    a, b = sc.pose(0.0).matrices[0], sc.pose(0.5).matrices[0]
    assert not np.allclose(a[:3, :3], b[:3, :3]) and np.allclose(np.linalg.det(b[:3, :3]), 1.0)


def test_same_time_same_image_and_time_moves(make_renderer, tmp_path):
    sc, _ = box_animated()
    r = make_renderer((96, 64))
    s = Settings()
    a = r.render(sc, None, s, time=2.0).image().copy()
    b = r.render(sc, None, s, time=2.0).image().copy()
    c = r.render(sc, None, s, time=0.5).image().copy()
    assert np.array_equal(a, b)
    assert np.abs(a.astype(int) - c.astype(int)).max() > 30


def test_cli_time_option(tmp_path, capsys):
    from PIL import Image

    from viewer.cli import main

    path = str(shared_asset("BoxAnimated/glTF-Binary/BoxAnimated.glb"))
    for t in ("0", "2"):
        assert main(["render", path, "-o", str(tmp_path / f"{t}.png"), "--size", "64x48", "--time", t]) == 0
    a, b = (np.asarray(Image.open(tmp_path / f"{t}.png")).astype(int) for t in ("0", "2"))
    assert np.abs(a - b).max() > 30
    capsys.readouterr()
