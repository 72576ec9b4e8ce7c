"""Write glTF files that carry KHR_lights_punctual lights and node animation: the project's own
test scene for the light importer (no file in ../shared has lights).

Geometry goes through trimesh's exporter; the lights, their nodes and an animation of one of
them are added to the JSON, with their data in a second, embedded buffer.

    python -m viewer.scene.gltf_writer assets/scenes/lights.gltf
"""

from __future__ import annotations

import base64
import json
import sys
from pathlib import Path

import numpy as np
import trimesh

from viewer.scene.gltf_extras import EXTENSION, LUMENS_PER_WATT

# The test scene's lights, in the renderer's units (W/sr, W/m^2); the file stores candela and lux.
TEST_LIGHTS = [
    {"name": "lamp", "type": "point", "color": [1.0, 0.8, 0.6], "intensity": 4.0, "range": 6.0,
     "translation": [0.0, 2.0, 0.0]},
    {"name": "spot", "type": "spot", "color": [0.6, 0.8, 1.0], "intensity": 12.0, "range": 9.0,
     "spot": {"innerConeAngle": 0.2, "outerConeAngle": 0.5},
     "translation": [2.0, 4.0, 2.0], "rotation": [-0.5, 0.0, 0.0, 0.8660254037844386]},  # -60 deg about X
    {"name": "sun", "type": "directional", "color": [1.0, 1.0, 0.95], "intensity": 2.0,
     "rotation": [-0.3826834323650898, 0.0, 0.0, 0.9238795325112867]},  # -45 deg about X
    {"name": "unbounded", "type": "point", "color": [1.0, 1.0, 1.0], "intensity": 0.5,
     "translation": [-2.5, 1.0, -1.5]},
]
# The lamp orbits: translation keys (LINEAR), one per second.
LAMP_TIMES = [0.0, 1.0, 2.0, 3.0, 4.0]
LAMP_PATH = [[0.0, 2.0, 0.0], [2.0, 2.0, 0.0], [2.0, 2.0, 2.0], [0.0, 2.0, 2.0], [0.0, 2.0, 0.0]]


def light_test_tree() -> dict:
    """The glTF JSON (with embedded buffers) of the light test scene."""
    floor = trimesh.creation.box((8.0, 0.2, 8.0))
    floor.apply_translation((0.0, -0.1, 0.0))
    block = trimesh.creation.box((1.0, 1.0, 1.0))
    block.apply_translation((1.5, 0.5, -1.0))
    scene = trimesh.Scene({"floor": floor, "block": block})
    files = trimesh.exchange.gltf.export_gltf(scene, embed_buffers=True)
    tree = json.loads(files["model.gltf"])
    return add_lights(tree, TEST_LIGHTS, animate={"lamp": (LAMP_TIMES, LAMP_PATH)})


def add_lights(tree: dict, lights: list[dict], animate: dict | None = None) -> dict:
    """Add KHR_lights_punctual lights, each on its own root node, and translation animations."""
    defs, nodes = [], tree.setdefault("nodes", [])
    scene = tree["scenes"][tree.get("scene", 0)]
    node_of = {}
    for light in lights:
        d = {"name": light["name"], "type": light["type"], "color": light["color"],
             "intensity": light["intensity"] * LUMENS_PER_WATT}
        if "range" in light:
            d["range"] = light["range"]
        if "spot" in light:
            d["spot"] = light["spot"]
        node = {"name": light["name"] + "_node", "extensions": {EXTENSION: {"light": len(defs)}}}
        for key in ("translation", "rotation"):
            if key in light:
                node[key] = light[key]
        defs.append(d)
        node_of[light["name"]] = len(nodes)
        scene.setdefault("nodes", []).append(len(nodes))
        nodes.append(node)
    tree.setdefault("extensions", {})[EXTENSION] = {"lights": defs}
    tree["extensionsUsed"] = sorted(set(tree.get("extensionsUsed", [])) | {EXTENSION})
    if animate:
        _add_animation(tree, {node_of[name]: keys for name, keys in animate.items()})
    return tree


def _add_animation(tree: dict, tracks: dict[int, tuple]) -> None:
    blob = b""
    accessors, views = tree.setdefault("accessors", []), tree.setdefault("bufferViews", [])
    buffer_index = len(tree.setdefault("buffers", []))
    channels, samplers = [], []

    def accessor(values: np.ndarray, kind: str) -> int:
        nonlocal blob
        data = np.ascontiguousarray(values, dtype="<f4").tobytes()
        views.append({"buffer": buffer_index, "byteOffset": len(blob), "byteLength": len(data)})
        acc = {"bufferView": len(views) - 1, "componentType": 5126, "count": len(values), "type": kind}
        if kind == "SCALAR":
            acc["min"], acc["max"] = [float(np.min(values))], [float(np.max(values))]
        accessors.append(acc)
        blob += data + b"\0" * (-len(data) % 4)
        return len(accessors) - 1

    for node, (times, path) in tracks.items():
        samplers.append({"input": accessor(np.asarray(times), "SCALAR"), "output": accessor(np.asarray(path), "VEC3"),
                         "interpolation": "LINEAR"})
        channels.append({"sampler": len(samplers) - 1, "target": {"node": node, "path": "translation"}})
    tree["buffers"].append({"byteLength": len(blob),
                            "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode()})
    tree.setdefault("animations", []).append({"name": "lights", "channels": channels, "samplers": samplers})


def write_light_test_scene(path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(light_test_tree(), indent=1, sort_keys=True) + "\n")
    return path


if __name__ == "__main__":
    import argparse

    parser = argparse.ArgumentParser(prog="python -m viewer.scene.gltf_writer",
                                     description="write the animated-lights glTF test scene")
    parser.add_argument("path", nargs="?", default="assets/scenes/lights.gltf", help="where to write it")
    print(write_light_test_scene(parser.parse_args().path))
