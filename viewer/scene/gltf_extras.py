"""A glTF file's animations and KHR_lights_punctual lights.

Light units: KHR_lights_punctual gives point and spot intensity in candela (lm/sr) and
directional intensity in lux (lm/m^2). The renderer works in radiometric units, so both are
divided by 683 lm/W, the luminous efficacy of 555 nm light at which the lumen is defined.
A light without `range` is unbounded in the spec; the renderer bounds its volume where the
inverse-square falloff drops below a cut-off (viewer.render.lighting.lights.RANGE_CUTOFF).

A broken animation channel or light is skipped with one warning naming it by its JSON pointer;
the others are read. A channel whose target has no node is ignored, as the spec says.
"""

from __future__ import annotations

import re

import numpy as np

from viewer.scene import transforms
from viewer.scene.animation import PATHS, WEIGHTS, AnimationInfo, Channel, Sampler
from viewer.scene.gltf_checks import Broken, items, obj, string
from viewer.scene.gltf_json import GltfDocument
from viewer.scene.property_animation import PropertyChannel, PropertyTarget, parse_pointer
from viewer.scene.model import LUMENS_PER_WATT, Light
EXTENSION = "KHR_lights_punctual"
POINTER = "KHR_animation_pointer"


def morph_target_count(doc: GltfDocument, node: int) -> int:
    """How many morph targets the mesh of a node has (0 without a mesh, or where it is broken)."""
    try:
        mi = doc.checks.node_reference(node, "mesh", "meshes")
        if mi is None:
            return 0
        return mesh_target_count(doc, mi)
    except Broken:
        return 0


def channel_target(doc: GltfDocument, a: int, k: int, c: dict):
    """What a channel drives: (node, path) of a node's transform or weights, a PropertyTarget of
    another property (KHR_animation_pointer), or None where the spec says to ignore it (no node)."""
    where = f"/animations/{a}/channels/{k}/target"
    target = obj(where, c.get("target"), False)
    path = target.get("path")
    if path == "pointer":  # KHR_animation_pointer: the target is a JSON pointer into the file
        at = f"{where}/extensions/{POINTER}/pointer"
        ext = obj(f"{where}/extensions/{POINTER}", obj(f"{where}/extensions", target.get("extensions")).get(POINTER), False)
        pointer = string(at, ext.get("pointer"))
        parts = pointer.split("/")
        if len(parts) == 4 and parts[0] == "" and parts[1] == "nodes" and parts[3] in PATHS + (WEIGHTS,) \
                and re.fullmatch(r"[0-9]+", parts[2]):
            return doc.checks.index(at, int(parts[2]), "nodes"), parts[3]
        prop = parse_pointer(pointer)
        if prop is None:
            raise Broken(at, f"'{pointer[:60]}' is not a property the viewer draws")
        into = {"visible": "nodes", "mesh_weights": "meshes", "material": "materials", "texture_transform": "materials",
                "camera": "cameras"}.get(prop.kind)
        if into is not None:
            doc.checks.index(at, prop.index, into)
        else:
            doc.checks.light(prop.index)
        return prop
    if path not in PATHS + (WEIGHTS,):
        raise Broken(f"{where}/path", f"{path!r} is not translation, rotation, scale, weights or pointer")
    if "node" not in target:
        return None
    return doc.checks.index(f"{where}/node", target["node"], "nodes"), path


def mesh_target_count(doc: GltfDocument, mesh: int) -> int:
    """How many morph targets a mesh's primitives have (the most of any; 0 where it is broken)."""
    try:
        return max((len(p["targets"]) for p in doc.checks.mesh(mesh)["primitives"]
                    if isinstance(p, dict) and isinstance(p.get("targets"), list)), default=0)
    except Broken:
        return 0


def read_channel(doc: GltfDocument, a: int, k: int, c, node_count: int) -> Channel | PropertyChannel | None:
    """One channel of animations[a], checked; None where it drives nothing (Broken if broken)."""
    c = obj(f"/animations/{a}/channels/{k}", c, False)
    target = channel_target(doc, a, k, c)
    if target is None:
        return None
    si = c.get("sampler")
    s = doc.checks.animation_sampler(a, si)
    where = f"/animations/{a}/samplers/{si}"
    interp = s.get("interpolation", "LINEAR")
    times = doc.accessor(s["input"])
    if times.shape[1] != 1:
        raise Broken(f"{where}/input", "is not a SCALAR accessor of key times")
    times = times[:, 0]
    values = doc.accessor(s["output"])
    per_key = 3 if interp == "CUBICSPLINE" else 1
    if isinstance(target, PropertyTarget):
        width = target.width if target.width is not None else mesh_target_count(doc, target.index)
        what = target.field
    else:
        node, path = target
        what = path
        if path == WEIGHTS:
            width = morph_target_count(doc, node)
            if width == 0:
                raise Broken(f"/animations/{a}/channels/{k}", f"drives the morph weights of node {node}, which has no morph targets")
        else:
            width = 4 if path == "rotation" else 3
    if width and values.size == len(times) * per_key * width:
        values = values.reshape(len(times) * per_key, width)
    if width == 0 or values.shape != (len(times) * per_key, width):
        raise Broken(where, f"has {len(times)} key times but {values.shape[0]} values of {values.shape[1]} ({what} has {width})")
    if not (np.all(np.isfinite(times)) and np.all(np.isfinite(values))):
        raise Broken(where, "has non-finite key times or values")
    if np.any(np.diff(times) < 0):
        raise Broken(f"{where}/input", "key times are not increasing")
    if isinstance(target, PropertyTarget):
        if target.kind == "visible":
            interp = "STEP"  # a flag: it does not blend (the extension asks for STEP)
            values = values[1::3] if per_key == 3 else values
        return PropertyChannel(target, Sampler(times, values, interp))
    return Channel(node, path, Sampler(times, values, interp))


def channels(doc: GltfDocument, a: int, warnings: list[str] | None) -> list:
    """The readable channels of animations[a] (Channel and PropertyChannel); each broken one
    skipped with a warning."""
    out = []
    try:
        anim = doc.checks.item("animations", a)
        raw = items(f"/animations/{a}/channels", anim.get("channels", []))
    except Broken as exc:
        if warnings is not None:
            warnings.append(f"/animations/{a} skipped: {exc}")
        return out
    for k, c in enumerate(raw):
        try:
            ch = read_channel(doc, a, k, c, len(doc.list("nodes")))
        except Broken as exc:
            if warnings is not None:
                warnings.append(f"/animations/{a}/channels/{k} skipped: {exc}")
            continue
        if ch is not None:
            out.append(ch)
    return out


def animation_infos(doc: GltfDocument, joints: set[int], played: list[Channel], warnings: list[str]) -> list[AnimationInfo]:
    """Name, duration and what each animation drives, for `viewer info` (the first, `played`, is
    the one the viewer plays)."""
    out = []
    for i, anim in enumerate(doc.list("animations")):
        everything = played if i == 0 else channels(doc, i, warnings)
        chans = [c for c in everything if isinstance(c, Channel)]
        moved = {c.node for c in chans if c.path != WEIGHTS}
        name = anim.get("name", f"animation {i}") if isinstance(anim, dict) else f"animation {i}"
        out.append(AnimationInfo(str(name), max((float(c.sampler.times[-1]) for c in everything), default=0.0),
                                 len(everything), len(moved), len(moved & joints), len({c.node for c in chans if c.path == WEIGHTS}),
                                 i == 0, len(everything) - len(chans)))
    return out


def lights(doc: GltfDocument, nodes: list[int], world: list[np.ndarray], warnings: list[str]) -> list[Light]:
    """The lights of the scene's nodes; a broken light, or a node's reference to one that does not
    exist, is skipped with a warning."""
    out = []
    for i in nodes:
        n = doc.list("nodes")[i]
        ext = n.get("extensions")
        ref = ext.get(EXTENSION) if isinstance(ext, dict) else None
        if not isinstance(ref, dict) or "light" not in ref:
            continue
        try:
            d = doc.checks.light(ref["light"])
        except Broken as exc:
            warnings.append(f"/nodes/{i}/extensions/{EXTENSION}/light skipped: {exc}")
            continue
        out.append(light_from(d, world[i], i, ref["light"]))
    return out


def light_from(d: dict, matrix: np.ndarray, node: int, source: int | None = None) -> Light:
    kind = d["type"]
    color = tuple(float(c) for c in d.get("color", (1.0, 1.0, 1.0)))
    intensity = float(d.get("intensity", 1.0))
    rng = d.get("range")
    spot = d.get("spot", {}) if kind == "spot" else {}
    outer = float(spot.get("outerConeAngle", np.pi / 4))
    inner = float(spot.get("innerConeAngle", 0.0))
    pos, direction = transforms.placement(matrix)
    return Light(kind, color, intensity / LUMENS_PER_WATT, tuple(pos), tuple(direction),
                 float(rng) if rng is not None else float("inf"), inner, outer, str(d.get("name", f"light{node}")), node=node,
                 source=source)
