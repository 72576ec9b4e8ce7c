"""The scenes of the hard cases (viewer/bench/stability.py), built in code: a closed room, a floor
to look along at grazing angles, quads from 0.01 to 50,000 units away, broken input files, and
any scene moved far from the origin or scaled."""

from __future__ import annotations

import copy
import dataclasses
from pathlib import Path

import numpy as np

from viewer.bench.stability_checks import SIZE
from viewer.scene import shapes, transforms
from viewer.scene.demos import SceneBuilder
from viewer.scene.model import Camera, Scene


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
    return out


def framed(scene: Scene, size=SIZE, direction=(0.6, 0.45, 1.0)) -> Camera:
    return Camera.framing(scene.bounds(), direction=direction, aspect=size[0] / size[1])


def grazing_camera():
    return Camera((0.0, 0.02, 10.0), (0.0, 0.0, -40.0), fov_y=40, near=0.01, far=200)  # 0.03 deg above the floor


def grazing_scene():
    b = floor_and_box()
    b.light(type="directional", direction=(0.2, -0.05, -1.0), intensity=2.0)  # grazing light too
    b.light(type="point", position=(1.0, 0.3, 2.0), intensity=2.0, range=5.0)
    return b.build()


PAIR_DEPTHS = (0.01, 1.0, 100.0, 5000.0, 50000.0)


def depth_stack():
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


def hdr_scene(intensity: float) -> Scene:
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
