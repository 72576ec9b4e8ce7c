"""KHR_animation_pointer and KHR_node_visibility: properties other than a node's transform that
change with time, and the scene's objects at a time t with them applied.

An animation channel of KHR_animation_pointer names its target by a JSON pointer into the file.
The viewer animates every property it draws: node translation, rotation, scale and morph weights
(those become ordinary node channels, viewer/scene/gltf_extras.py), and here node visibility, a
mesh's default morph weights, material factors (base colour, metallic, roughness, emission and
its strength, alpha cut-off, normal scale, occlusion strength) and texture transforms (offset,
rotation, scale of any slot), light colour, intensity, range and cone angles, and camera field of
view, aspect ratio, planes and orthographic extent. A pointer to anything else is skipped with
one warning naming it.

KHR_node_visibility hides a node and everything below it: its meshes and its lights (not its
cameras). A visible flag animates with STEP interpolation; any value but 0 is visible.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, replace

import numpy as np

from viewer.scene.animation import Sampler

VISIBILITY = "KHR_node_visibility"
TEXTURE_SLOTS = {"pbrMetallicRoughness/baseColorTexture": "base_color",
                 "pbrMetallicRoughness/metallicRoughnessTexture": "metallic_roughness", "normalTexture": "normal",
                 "occlusionTexture": "occlusion", "emissiveTexture": "emissive"}
_SLOT = "|".join(re.escape(k) for k in TEXTURE_SLOTS)
# pointer pattern -> (what it animates, the field, its components; None: the mesh's morph targets)
POINTERS = [
    (r"/nodes/(\d+)/extensions/KHR_node_visibility/visible", "visible", "visible", 1),
    (r"/meshes/(\d+)/weights", "mesh_weights", "weights", None),
    (r"/materials/(\d+)/pbrMetallicRoughness/baseColorFactor", "material", "base_color", 4),
    (r"/materials/(\d+)/pbrMetallicRoughness/metallicFactor", "material", "metallic", 1),
    (r"/materials/(\d+)/pbrMetallicRoughness/roughnessFactor", "material", "roughness", 1),
    (r"/materials/(\d+)/emissiveFactor", "material", "emissive", 3),
    (r"/materials/(\d+)/alphaCutoff", "material", "alpha_cutoff", 1),
    (r"/materials/(\d+)/normalTexture/scale", "material", "normal_scale", 1),
    (r"/materials/(\d+)/occlusionTexture/strength", "material", "occlusion_strength", 1),
    (r"/materials/(\d+)/extensions/KHR_materials_emissive_strength/emissiveStrength", "material", "emissive_strength", 1),
    (rf"/materials/(\d+)/({_SLOT})/extensions/KHR_texture_transform/(offset|scale)", "texture_transform", None, 2),
    (rf"/materials/(\d+)/({_SLOT})/extensions/KHR_texture_transform/(rotation)", "texture_transform", None, 1),
    (r"/extensions/KHR_lights_punctual/lights/(\d+)/color", "light", "color", 3),
    (r"/extensions/KHR_lights_punctual/lights/(\d+)/intensity", "light", "intensity", 1),
    (r"/extensions/KHR_lights_punctual/lights/(\d+)/range", "light", "range", 1),
    (r"/extensions/KHR_lights_punctual/lights/(\d+)/spot/innerConeAngle", "light", "inner_cone", 1),
    (r"/extensions/KHR_lights_punctual/lights/(\d+)/spot/outerConeAngle", "light", "outer_cone", 1),
    (r"/cameras/(\d+)/perspective/yfov", "camera", "yfov", 1),
    (r"/cameras/(\d+)/perspective/aspectRatio", "camera", "aspect", 1),
    (r"/cameras/(\d+)/perspective/znear", "camera", "near", 1),
    (r"/cameras/(\d+)/perspective/zfar", "camera", "far", 1),
    (r"/cameras/(\d+)/orthographic/xmag", "camera", "xmag", 1),
    (r"/cameras/(\d+)/orthographic/ymag", "camera", "ymag", 1),
    (r"/cameras/(\d+)/orthographic/znear", "camera", "near", 1),
    (r"/cameras/(\d+)/orthographic/zfar", "camera", "far", 1),
]
_COMPILED = [(re.compile(f"^{p}$"), kind, field, width) for p, kind, field, width in POINTERS]


@dataclass(frozen=True)
class PropertyTarget:
    kind: str  # visible, mesh_weights, material, texture_transform, light, camera
    index: int  # the node, mesh, material (a scene material once loaded), light or camera
    field: str  # the property; for a texture transform "slot:offset|rotation|scale"
    width: int | None  # components per key; None: the mesh's morph target count


@dataclass
class PropertyChannel:
    target: PropertyTarget
    sampler: Sampler

    def at(self, t: float) -> np.ndarray:
        return np.asarray(self.sampler(t), dtype=np.float64).reshape(-1)


def parse_pointer(pointer: str) -> PropertyTarget | None:
    """The property a KHR_animation_pointer pointer names, or None where the viewer does not draw it."""
    for pattern, kind, field, width in _COMPILED:
        m = pattern.match(pointer)
        if m:
            if kind == "texture_transform":
                return PropertyTarget(kind, int(m.group(1)), f"{TEXTURE_SLOTS[m.group(2)]}:{m.group(3)}", width)
            return PropertyTarget(kind, int(m.group(1)), field, width)
    return None


def of_kind(channels: list[PropertyChannel], kind: str, index: int | None = None) -> list[PropertyChannel]:
    return [c for c in channels if c.target.kind == kind and (index is None or c.target.index == index)]


# ---- visibility -------------------------------------------------------------------------------------

def hidden_nodes(parents: list[int], visible: dict[int, bool], channels: list[PropertyChannel], t: float) -> frozenset:
    """The nodes hidden at t: a node is visible only if it and every node above it are."""
    own = dict(visible)
    for c in of_kind(channels, "visible"):
        own[c.target.index] = bool(c.at(t)[0] != 0.0)
    if all(own.values()):
        return frozenset()
    hidden: dict[int, bool] = {}

    def is_hidden(i: int) -> bool:
        path = []
        while i >= 0 and i not in hidden:
            path.append(i)
            i = parents[i]
        above = hidden.get(i, False) if i >= 0 else False
        for j in reversed(path):
            above = above or not own.get(j, True)
            hidden[j] = above
        return hidden[path[0]] if path else above

    return frozenset(i for i in range(len(parents)) if is_hidden(i))


# ---- materials, lights, cameras -----------------------------------------------------------------------

def material_at(material, channels: list[PropertyChannel], t: float):
    """A copy of `material` with its animated factors and texture transforms at t."""
    changes, parts = {}, {}
    for c in channels:
        v = c.at(t)
        if c.target.kind == "material":
            field = c.target.field
            changes[field] = tuple(float(x) for x in v) if field in ("base_color", "emissive") else float(v[0])
        else:
            slot, part = c.target.field.split(":")
            parts.setdefault(slot, dict(zip(("offset", "rotation", "scale"), material.uv_transform_parts.get(
                slot, ((0.0, 0.0), 0.0, (1.0, 1.0))))))[part] = tuple(v) if part != "rotation" else float(v[0])
    if "base_color" in changes:
        changes["base_color"] = tuple(float(np.clip(x, 0.0, 1.0)) for x in changes["base_color"])
    for key in ("metallic", "roughness"):
        if key in changes:
            changes[key] = float(np.clip(changes[key], 0.0, 1.0))
    if parts:
        from viewer.scene.texture_transform import uv_matrix

        transforms = dict(material.uv_transforms)
        for slot, p in parts.items():
            transforms[slot] = uv_matrix(p["offset"], p["rotation"], p["scale"])
        changes["uv_transforms"] = transforms
    return replace(material, **changes)


def light_at(light, channels: list[PropertyChannel], t: float, lumens_per_watt: float):
    changes = {}
    for c in channels:
        v = c.at(t)
        if c.target.field == "color":
            changes["color"] = tuple(float(max(x, 0.0)) for x in v)
        elif c.target.field == "intensity":
            changes["intensity"] = max(float(v[0]), 0.0) / lumens_per_watt
        elif c.target.field == "range":
            changes["range"] = max(float(v[0]), 1e-9)
        else:
            changes[c.target.field] = float(np.clip(v[0], 0.0, np.pi / 2))
    out = replace(light, **changes)
    if out.type == "spot" and not out.inner_cone < out.outer_cone:
        out = replace(out, inner_cone=max(out.outer_cone - 1e-6, 0.0))
    return out


def camera_at(camera, channels: list[PropertyChannel], t: float):
    """A viewer.scene.cameras.FileCamera with its animated projection at t (kept valid)."""
    values = {c.target.field: float(c.at(t)[0]) for c in channels}
    changes = {}
    if "yfov" in values and camera.projection == "perspective":
        changes["fov_y"] = float(np.clip(np.degrees(values["yfov"]), 0.01, 179.0))
    if "near" in values:
        changes["near"] = max(values["near"], 1e-9) if camera.projection == "perspective" else max(values["near"], 0.0)
    if "far" in values:
        changes["far"] = values["far"]
    if "aspect" in values and values["aspect"] > 0:
        changes["aspect"] = values["aspect"]
    if camera.projection == "orthographic" and ("xmag" in values or "ymag" in values):
        ymag = abs(values.get("ymag", camera.ortho_height)) or camera.ortho_height
        xmag = abs(values.get("xmag", (camera.aspect or 1.0) * camera.ortho_height)) or ymag
        changes.update(ortho_height=ymag, aspect=xmag / ymag)
    out = replace(camera, **changes)
    if not out.far > out.near:
        out = replace(out, far=out.near * 1e6 if out.near > 0 else 1e6)
    return out


def key_times(channels: list[PropertyChannel]) -> list[float]:
    """Times at which a bound over the clip is taken: every key (linear and step keys have their
    extremes there) and, between the keys of a cubic spline, 15 more (a Hermite segment's bulge is
    found to a few per cent of its height; the bound is sampled, not proven, there)."""
    times = set()
    for c in channels:
        k = np.asarray(c.sampler.times, dtype=np.float64)
        times.update(k.tolist())
        steps = 16 if c.sampler.interpolation == "CUBICSPLINE" else 2
        for u in np.arange(1, steps) / steps:
            times.update((k[:-1] + u * (k[1:] - k[:-1])).tolist())
    return sorted(times)
