"""Scene extensions: EXT_mesh_gpu_instancing, KHR_node_visibility and KHR_animation_pointer (every
property the viewer draws), checked in the G-buffer where they change the picture and on the scene
model where they change its data."""

from __future__ import annotations

import json

import numpy as np
import pytest

from viewer.render.settings import Settings
from viewer.scene import gltf_builder, load_scene
from viewer.scene.gltf_builder import GltfBuilder
from viewer.scene.model import Camera

SIZE = (96, 48)
QUAD = np.array([[-0.4, -0.4, 0.0], [0.4, -0.4, 0.0], [0.4, 0.4, 0.0], [-0.4, 0.4, 0.0]])
UV = np.array([[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]])


def write(tmp_path, tree, name="scene.gltf"):
    path = tmp_path / name
    path.write_text(json.dumps(tree))
    return path


def pointer(b: GltfBuilder, target: str, times, values, interpolation="LINEAR") -> None:
    """A KHR_animation_pointer channel in the file's first animation."""
    anims = b.t.setdefault("animations", [])
    if not anims:
        anims.append({"name": "animation", "channels": [], "samplers": []})
    a = anims[0]
    values = np.asarray(values, dtype=float)
    a["samplers"].append({"input": b.accessor(np.asarray(times, float)), "output": b.accessor(values.reshape(len(times), -1)
                                                                                             if values.ndim > 1 else values),
                          "interpolation": interpolation})
    a["channels"].append({"sampler": len(a["samplers"]) - 1,
                          "target": {"path": "pointer", "extensions": {"KHR_animation_pointer": {"pointer": target}}}})


def three_quads(b: GltfBuilder) -> tuple[int, int, int]:
    """Quads at x = -1, 0, 1, each with its own material; returns their nodes. An orthographic camera
    looks at them head-on from +Z."""
    nodes = []
    for k, x in enumerate((-1.0, 0.0, 1.0)):
        mat = b.material(pbrMetallicRoughness={"baseColorFactor": [1.0, 1.0, 1.0, 1.0], "metallicFactor": 0.0})
        mesh = b.mesh([{"attributes": {"POSITION": b.accessor(QUAD), "TEXCOORD_0": b.accessor(UV)},
                        "indices": b.indices([[0, 1, 2], [0, 2, 3]]), "material": mat}])
        nodes.append(b.node(root=True, mesh=mesh, translation=[x, 0.0, 0.0]))
    return tuple(nodes)


def head_on(sc) -> Camera:
    return Camera((0.0, 0.0, 5.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0), 45.0, 0.1, 20.0, "orthographic", 1.0)


def column(x: float) -> int:
    """The pixel column of world x in the head-on view (4 wide: half-height 1 at aspect 2)."""
    return int((x / 4.0 + 0.5) * SIZE[0])


def coverage(make_renderer, sc, t: float) -> tuple[bool, bool, bool]:
    """Whether each quad's centre pixel shows geometry in the G-buffer at time t."""
    s = Settings()
    s.render.view = "albedo"
    frame = make_renderer(SIZE).render(sc, head_on(sc), s, time=t)
    depth = frame.target("vdepth")
    row = SIZE[1] // 2
    return tuple(bool(depth[row, column(x)] > 0) for x in (-1.0, 0.0, 1.0))


def albedo_at(make_renderer, sc, t: float, x: float) -> np.ndarray:
    s = Settings()
    s.render.view = "albedo"
    frame = make_renderer(SIZE).render(sc, head_on(sc), s, time=t)
    return frame.target("albedo")[SIZE[1] // 2, column(x), :3].astype(int)


def test_node_visibility_hides_a_node_and_everything_below_it(make_renderer, tmp_path):
    b = GltfBuilder()
    left, middle, right = three_quads(b)
    b.t["nodes"][left]["extensions"] = {"KHR_node_visibility": {"visible": False}}
    child = b.node(mesh=b.t["nodes"][left]["mesh"], translation=[0.0, 0.9, 0.0])  # below the hidden one
    b.t["nodes"][left]["children"] = [child]
    b.t["nodes"][right]["extensions"] = {"KHR_node_visibility": {"visible": True}}
    b.t["extensionsUsed"] = ["KHR_node_visibility"]
    sc = load_scene(str(write(tmp_path, b.tree())))
    assert sc.hidden_nodes(0.0) == {left, child}
    assert coverage(make_renderer, sc, 0.0) == (False, True, True)


def test_visibility_animates_by_pointer_with_step(make_renderer, tmp_path):
    b = GltfBuilder()
    left, middle, right = three_quads(b)
    pointer(b, f"/nodes/{middle}/extensions/KHR_node_visibility/visible", [0.0, 1.0, 2.0], [1.0, 0.0, 1.0], "STEP")
    b.t["extensionsUsed"] = ["KHR_node_visibility", "KHR_animation_pointer"]
    sc = load_scene(str(write(tmp_path, b.tree())))
    assert sc.warnings == [] and sc.animated and sc.geometry_animated
    assert coverage(make_renderer, sc, 0.5) == (True, True, True)
    assert coverage(make_renderer, sc, 1.5) == (True, False, True)
    assert not sc.pose(0.5).same_as(sc.pose(1.5))  # velocity and the plan see the change
    assert coverage(make_renderer, sc, 2.5) == (True, True, True)


def test_material_factors_animate_by_pointer(make_renderer, tmp_path):
    b = GltfBuilder()
    left, middle, right = three_quads(b)
    pointer(b, "/materials/1/pbrMetallicRoughness/baseColorFactor", [0.0, 2.0], [[1.0, 0.0, 0.0, 1.0], [0.0, 0.0, 1.0, 1.0]])
    pointer(b, "/materials/1/pbrMetallicRoughness/roughnessFactor", [0.0, 2.0], [0.2, 0.8])
    pointer(b, "/materials/2/emissiveFactor", [0.0, 2.0], [[0.0, 0.0, 0.0], [1.0, 0.5, 0.0]])
    b.t["extensionsUsed"] = ["KHR_animation_pointer"]
    sc = load_scene(str(write(tmp_path, b.tree())))
    assert sc.warnings == [] and sc.animated and not sc.geometry_animated
    start, middle_time = sc.pose(0.0), sc.pose(1.0)
    m = middle_time.material(sc, sc.meshes[sc.instances[1].mesh].material)
    assert m.base_color == pytest.approx((0.5, 0.0, 0.5, 1.0)) and m.roughness == pytest.approx(0.5)
    assert middle_time.material(sc, sc.meshes[sc.instances[2].mesh].material).emissive == pytest.approx((0.5, 0.25, 0.0))
    assert start.material(sc, sc.meshes[sc.instances[0].mesh].material).base_color == (1.0, 1.0, 1.0, 1.0)  # not animated
    red, mid = albedo_at(make_renderer, sc, 0.0, 0.0), albedo_at(make_renderer, sc, 1.0, 0.0)
    assert red[0] > 250 and red[2] < 5, red
    assert abs(mid[0] - mid[2]) <= 2 and 160 < mid[0] < 200, mid  # linear 0.5 stored as sRGB 188


def test_texture_transforms_lights_cameras_and_mesh_weights_animate_by_pointer(tmp_path):
    b = GltfBuilder()
    three_quads(b)
    tex = b.texture(np.full((2, 2, 4), 255, np.uint8))
    b.t["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = {
        "index": tex, "extensions": {"KHR_texture_transform": {"offset": [0.0, 0.0], "scale": [2.0, 2.0]}}}
    pointer(b, "/materials/0/pbrMetallicRoughness/baseColorTexture/extensions/KHR_texture_transform/offset",
            [0.0, 1.0], [[0.0, 0.0], [0.5, 0.25]])
    b.t["extensions"] = {"KHR_lights_punctual": {"lights": [{"type": "spot", "intensity": 683.0, "range": 4.0,
                                                             "spot": {"innerConeAngle": 0.1, "outerConeAngle": 0.5}}]}}
    b.node(root=True, extensions={"KHR_lights_punctual": {"light": 0}}, translation=[0.0, 2.0, 0.0])
    pointer(b, "/extensions/KHR_lights_punctual/lights/0/intensity", [0.0, 1.0], [683.0, 2049.0])
    pointer(b, "/extensions/KHR_lights_punctual/lights/0/color", [0.0, 1.0], [[1.0, 1.0, 1.0], [1.0, 0.0, 0.0]])
    pointer(b, "/extensions/KHR_lights_punctual/lights/0/spot/outerConeAngle", [0.0, 1.0], [0.5, 0.9])
    b.node(root=True, camera=b.camera(type="perspective", perspective={"yfov": 0.5, "znear": 0.1, "zfar": 50.0}),
           translation=[0.0, 0.0, 6.0])
    pointer(b, "/cameras/0/perspective/yfov", [0.0, 1.0], [0.5, 1.0])
    pointer(b, "/cameras/0/perspective/zfar", [0.0, 1.0], [50.0, 100.0])
    pointer(b, "/asset/generator", [0.0, 1.0], [0.0, 1.0])  # not a property anything draws
    b.t["extensionsUsed"] = ["KHR_animation_pointer", "KHR_texture_transform", "KHR_lights_punctual"]
    sc = load_scene(str(write(tmp_path, b.tree())))
    assert len(sc.warnings) == 1 and "'/asset/generator' is not a property the viewer draws" in sc.warnings[0], sc.warnings
    from viewer.scene.texture_transform import uv_matrix

    m = sc.pose(0.5).material(sc, sc.meshes[sc.instances[0].mesh].material)
    assert np.allclose(m.uv_transform("base_color"), uv_matrix((0.25, 0.125), 0.0, (2.0, 2.0)))
    light = sc.lights_at(0.5)[0]
    assert light.intensity == pytest.approx(2.0) and light.color == pytest.approx((1.0, 0.5, 0.5))
    assert light.outer_cone == pytest.approx(0.7) and light.range == 4.0
    assert sc.lights_at(0.0)[0].intensity == pytest.approx(1.0)
    cam = sc.file_camera(0, 0.5)
    assert cam.fov_y == pytest.approx(np.degrees(0.75)) and cam.far == pytest.approx(75.0)
    tree = gltf_builder.morphed_grid(animated=False)
    tree["extensionsUsed"] = ["KHR_animation_pointer"]
    b2 = GltfBuilder()
    b2.t = {k: v for k, v in tree.items() if k != "buffers"}
    import base64

    b2.blob = bytearray(base64.b64decode(tree["buffers"][0]["uri"].split(",", 1)[1]))
    pointer(b2, "/meshes/0/weights", [0.0, 2.0], [[0.0, 0.0], [1.0, 0.5]])
    grid = load_scene(str(write(tmp_path, b2.tree(), "grid.gltf")))
    assert grid.warnings == [] and grid.geometry_animated
    assert np.allclose(grid.pose(1.0).weights[0], [0.5, 0.25])


def test_gpu_instancing_draws_each_instance_in_one_call(make_renderer, tmp_path):
    """EXT_mesh_gpu_instancing: three instances of one quad from TRANSLATION, ROTATION and SCALE,
    each in the node's frame (the node moves them all), drawn as one instanced draw."""
    b = GltfBuilder()
    mat = b.material(pbrMetallicRoughness={"metallicFactor": 0.0})
    mesh = b.mesh([{"attributes": {"POSITION": b.accessor(QUAD)}, "indices": b.indices([[0, 1, 2], [0, 2, 3]]),
                    "material": mat}])
    turn = [0.0, 0.0, np.sin(np.pi / 8), np.cos(np.pi / 8)]
    b.node(root=True, mesh=mesh, translation=[0.0, 0.1, 0.0], extensions={"EXT_mesh_gpu_instancing": {"attributes": {
        "TRANSLATION": b.accessor(np.array([[-1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])),
        "ROTATION": b.accessor(np.array([[0.0, 0.0, 0.0, 1.0], turn, [0.0, 0.0, 0.0, 1.0]])),
        "SCALE": b.accessor(np.array([[1.0, 1.0, 1.0], [1.0, 1.0, 1.0], [0.5, 0.5, 0.5]]))}}})
    b.t["extensionsUsed"] = b.t["extensionsRequired"] = ["EXT_mesh_gpu_instancing"]
    sc = load_scene(str(write(tmp_path, b.tree())))
    assert sc.warnings == [] and len(sc.instances) == 3 and len(sc.meshes) == 1
    lo, hi = sc.bounds()
    assert lo[0] == pytest.approx(-1.4) and hi[0] == pytest.approx(1.2) and hi[1] == pytest.approx(0.1 + 0.4 * np.sqrt(2))
    s = Settings()
    s.render.view = "albedo"
    frame = make_renderer(SIZE).render(sc, head_on(sc), s)
    assert frame.stats["gbuffer_draws"] == 1
    assert coverage(make_renderer, sc, 0.0) == (True, True, True)


def test_the_plan_bounds_animated_properties_over_the_clip(tmp_path):
    """Emission that starts at 0 and a light that starts dark: the plan keeps the emission term,
    bloom and the light volumes at every time (pruning never changes the image)."""
    from viewer.render.graph.pipeline import plan

    b = GltfBuilder()
    three_quads(b)
    pointer(b, "/materials/0/emissiveFactor", [0.0, 2.0], [[0.0, 0.0, 0.0], [4.0, 2.0, 1.0]])
    b.t["extensions"] = {"KHR_lights_punctual": {"lights": [{"type": "point", "intensity": 0.0, "range": 3.0}]}}
    b.node(root=True, extensions={"KHR_lights_punctual": {"light": 0}}, translation=[0.0, 0.0, 1.0])
    pointer(b, "/extensions/KHR_lights_punctual/lights/0/intensity", [0.0, 2.0], [0.0, 500.0])
    b.t["extensionsUsed"] = ["KHR_animation_pointer", "KHR_lights_punctual"]
    sc = load_scene(str(write(tmp_path, b.tree())))
    p = plan(sc, Settings(), (96, 48), time=0.0, playing=False)
    assert "emission" in p.step("screen_lighting").terms_on
    assert p.step("bloom").runs and p.step("light_volumes").runs
