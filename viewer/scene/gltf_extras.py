"""The glTF node tree with its animations, and KHR_lights_punctual lights.

Light units: KHR_lights_punctual gives point and spot intensity in candela (lm/sr) and
directional intensity in lux (lm/m^2). The renderer works in radiometric units, so both are
divided by 683 lm/W, the luminous efficacy of 555 nm light at which the lumen is defined.
A light without `range` is unbounded in the spec; the renderer bounds its volume where the
inverse-square falloff drops below a cut-off (viewer.render.lights.RANGE_CUTOFF).
"""

from __future__ import annotations

import numpy as np

from viewer.scene import transforms
from viewer.scene.animation import INTERPOLATIONS, PATHS, WEIGHTS, AnimationInfo, Channel, NodeGraph, Sampler
from viewer.scene.gltf_json import GltfDocument
from viewer.scene.model import Light

LUMENS_PER_WATT = 683.0
EXTENSION = "KHR_lights_punctual"


def node_graph(doc: GltfDocument, warnings: list[str]) -> NodeGraph:
    nodes = doc.list("nodes")
    parents = [-1] * len(nodes)
    rest = []
    for i, n in enumerate(nodes):
        if not isinstance(n, dict):
            doc.fail(f"node {i} is not an object")
        for c in n.get("children", []):
            if not (isinstance(c, int) and 0 <= c < len(nodes)) or c == i:
                doc.fail(f"node {i} has a bad child {c!r}")
            if parents[c] != -1:
                doc.fail(f"node {c} has two parents")
            parents[c] = i
        if "matrix" in n:
            m = np.asarray(n["matrix"], dtype=np.float64)
            if m.shape != (16,) or not np.all(np.isfinite(m)):
                doc.fail(f"node {i} has a bad matrix")
            rest.append(("matrix", m.reshape(4, 4).T))
        else:
            rest.append((_vec(doc, n, "translation", (0, 0, 0), i), _vec(doc, n, "rotation", (0, 0, 0, 1), i),
                         _vec(doc, n, "scale", (1, 1, 1), i)))
    graph = NodeGraph(parents, rest)
    animations = doc.list("animations")
    if animations:
        graph.channels = _channels(doc, animations[0], len(nodes), warnings)
    return graph


def _vec(doc, node: dict, key: str, default, i: int) -> np.ndarray:
    v = np.asarray(node.get(key, default), dtype=np.float64)
    if v.shape != (len(default),) or not np.all(np.isfinite(v)):
        doc.fail(f"node {i} has a bad {key}")
    return v


def morph_target_count(doc: GltfDocument, node: int) -> int:
    """How many morph targets the mesh of a node has (0 without a mesh)."""
    n = doc.list("nodes")[node]
    if "mesh" not in n:
        return 0
    prims = doc.list("meshes")[n["mesh"]].get("primitives", [])
    return max((len(p.get("targets", [])) for p in prims), default=0)


def _channels(doc: GltfDocument, anim: dict, node_count: int, warnings: list[str] | None = None) -> list[Channel]:
    samplers = anim.get("samplers", [])
    out = []
    for c in anim.get("channels", []):
        target = c.get("target", {})
        node, path = target.get("node"), target.get("path")
        if path not in PATHS + (WEIGHTS,) or node is None:
            continue  # no node: the spec says to ignore the channel
        if not (isinstance(node, int) and 0 <= node < node_count):
            doc.fail(f"an animation channel targets node {node!r}, which does not exist")
        si = c.get("sampler")
        if not (isinstance(si, int) and 0 <= si < len(samplers)):
            doc.fail(f"an animation channel uses sampler {si!r}, which does not exist")
        s = samplers[si]
        interp = s.get("interpolation", "LINEAR")
        if interp not in INTERPOLATIONS:
            doc.fail(f"animation sampler {si} has unknown interpolation {interp!r}")
        times = doc.accessor(s.get("input"))[:, 0]
        values = doc.accessor(s.get("output"))
        per_key = 3 if interp == "CUBICSPLINE" else 1
        if path == WEIGHTS:
            width = morph_target_count(doc, node)
            if width == 0:
                if warnings is not None:
                    warnings.append(f"an animation drives the morph weights of node {node}, which has no morph targets: ignored")
                continue
            if values.size == len(times) * per_key * width:
                values = values.reshape(len(times) * per_key, width)
        else:
            width = 4 if path == "rotation" else 3
        if len(times) == 0 or values.shape != (len(times) * per_key, width) or not np.all(np.diff(times) >= 0) \
                or not (np.all(np.isfinite(times)) and np.all(np.isfinite(values))):
            doc.fail(f"animation sampler {si} has {len(times)} key times but {values.shape[0]} values of {values.shape[1]}"
                     + (f" (node {node} has {width} morph targets)" if path == WEIGHTS else ""))
        out.append(Channel(node, path, Sampler(times, values, interp)))
    return out


def animation_infos(doc: GltfDocument, joints: set[int]) -> list[AnimationInfo]:
    """Name, duration and what each animation drives, for `viewer info`."""
    out = []
    for i, anim in enumerate(doc.list("animations")):
        channels = _channels(doc, anim, len(doc.list("nodes")))
        moved = {c.node for c in channels if c.path != WEIGHTS}
        out.append(AnimationInfo(str(anim.get("name", f"animation {i}")), max((float(c.sampler.times[-1]) for c in channels), default=0.0),
                                 len(channels), len(moved), len(moved & joints), len({c.node for c in channels if c.path == WEIGHTS}),
                                 i == 0))
    return out


def lights(doc: GltfDocument, world: list[np.ndarray]) -> list[Light]:
    ext = doc.tree.get("extensions", {}).get(EXTENSION, {})
    defs = ext.get("lights", []) if isinstance(ext, dict) else []
    out = []
    for i, n in enumerate(doc.list("nodes")):
        ref = n.get("extensions", {}).get(EXTENSION, {}) if isinstance(n.get("extensions"), dict) else {}
        if "light" not in ref:
            continue
        li = ref["light"]
        if not (isinstance(li, int) and 0 <= li < len(defs)):
            doc.fail(f"node {i} uses light {li!r}, which does not exist")
        out.append(light_from(doc, defs[li], world[i], i))
    return out


def light_from(doc, d: dict, matrix: np.ndarray, node: int) -> Light:
    kind = d.get("type")
    if kind not in ("point", "spot", "directional"):
        doc.fail(f"light has unknown type {kind!r}")
    color = tuple(float(c) for c in d.get("color", (1.0, 1.0, 1.0)))
    intensity = float(d.get("intensity", 1.0))
    rng = d.get("range")
    spot = d.get("spot", {}) if kind == "spot" else {}
    outer = float(spot.get("outerConeAngle", np.pi / 4))
    inner = float(spot.get("innerConeAngle", 0.0))
    if len(color) != 3 or not np.all(np.isfinite(color)) or not np.isfinite(intensity) or intensity < 0:
        doc.fail("light has a bad color or intensity")
    if rng is not None and not (isinstance(rng, (int, float)) and rng >= 0):
        doc.fail(f"light has a bad range {rng!r}")
    if kind == "spot" and not (0 <= inner < outer <= np.pi / 2):
        doc.fail(f"spot light cone angles inner {inner} and outer {outer} are not 0 <= inner < outer <= pi/2")
    pos, direction = transforms.placement(matrix)
    return Light(kind, color, intensity / LUMENS_PER_WATT, tuple(pos), tuple(direction),
                 float(rng) if rng is not None else float("inf"), inner, outer, d.get("name", f"light{node}"), node=node)
