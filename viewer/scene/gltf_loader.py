"""A glTF 2.0 document -> the scene model (viewer.scene.model), read by the project itself.

Everything the spec puts in a file that changes what is drawn is read here: every primitive
mode that makes triangles (lists, strips, fans; indexed or not), sparse and normalised
accessors, TEXCOORD_0/1, COLOR_0, TANGENT, skins (JOINTS_n/WEIGHTS_n and inverse bind matrices),
morph targets (POSITION, NORMAL and TANGENT deltas, default weights), materials with per-texture
samplers, UV sets and KHR_texture_transform, cameras, and the node tree of the file's scene;
compressed geometry (KHR_draco_mesh_compression, EXT/KHR_meshopt_compression) and textures
(KHR_texture_basisu, EXT_texture_webp, EXT_texture_avif), and EXT_mesh_gpu_instancing.
Extensions in `extensionsRequired` that are not implemented refuse the file; unknown entries
of `extensionsUsed` are named in one warning each.

Only what the file's scene uses is read: the nodes under its roots, their meshes, the materials
of those primitives and their textures. A broken object is skipped with one warning naming it
by its JSON pointer (viewer/scene/gltf_checks.py): an attribute (normals are then made, UVs
dropped), a primitive, a texture (the material is drawn without it), a material (the default
material), a skin (the mesh is drawn in its bind pose), a camera, a light, an animation channel.
A file whose scene has geometry of which not one primitive can be read is refused (unless the
file only lacks the bytes, see gltf_checks.Absent: it is drawn empty).

Conventions on the way in: UVs are flipped to v = 0 at the bottom (textures are uploaded
flipped to match), and a texture transform is conjugated into that convention. A mesh that
does not deform is stored relative to its centre (so float32 keeps its precision far from the
origin) and its instances carry the centre in their matrix; a skinned mesh keeps its bind-pose
coordinates, because its joints place it.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import replace

import numpy as np

from viewer.scene import gltf_extras, transforms
from viewer.scene.cameras import file_cameras
from viewer.scene.draco_codec import EXTENSION as DRACO, DracoPrimitive
from viewer.scene.geometry import build_mesh
from viewer.scene.gltf_checks import MAX_DERIVED_BYTES, Absent, Broken, finite, items, obj
from viewer.scene.gltf_json import GltfDocument
from viewer.scene.gltf_metadata import asset_metadata
from viewer.scene.gltf_nodes import node_tree
from viewer.scene.property_animation import VISIBILITY, PropertyChannel
from viewer.scene.animation import Channel
from viewer.scene.gltf_materials import Materials
from viewer.scene.model import Instance, Material, Scene, Skin

# What the loader implements; anything else in extensionsRequired refuses the file.
SUPPORTED_EXTENSIONS = {
    "KHR_lights_punctual": "point, spot and directional lights",
    "KHR_materials_emissive_strength": "emission above 1",
    "KHR_texture_transform": "UV offset, rotation, scale and texCoord per texture",
    "KHR_mesh_quantization": "integer and normalised vertex attributes",
    DRACO: "Draco-compressed geometry (DracoPy)",
    "EXT_meshopt_compression": "meshopt-compressed buffer views (meshopt)",
    "KHR_meshopt_compression": "meshopt-compressed buffer views, colour filter included (meshopt)",
    "KHR_texture_basisu": "KTX2 textures with Basis Universal data (opengl_basisu)",
    "EXT_texture_webp": "WebP textures (Pillow)",
    "EXT_texture_avif": "AVIF textures (Pillow)",
    "EXT_mesh_gpu_instancing": "instances of a mesh from per-instance TRS accessors",
    "KHR_animation_pointer": "animation by JSON pointer of node transforms, visibility and morph weights, mesh "
                             "weights, material factors and texture transforms, lights and cameras",
    VISIBILITY: "nodes hidden with everything below them (meshes and lights), animatable",
    "KHR_materials_clearcoat": "a clear coat: a second GGX lobe with its own roughness and normal",
    "KHR_materials_sheen": "sheen (cloth): the Charlie lobe, with its albedo scaling of the base",
    "KHR_materials_specular": "the dielectric's F0 colour and F90",
    "KHR_materials_ior": "the dielectric's F0 from its index of refraction",
    "KHR_materials_iridescence": "thin-film interference over the base",
    "KHR_materials_anisotropy": "anisotropic GGX along a rotated tangent direction",
    "KHR_materials_unlit": "the base colour alone, no light",
    "KHR_materials_pbrSpecularGlossiness": "the specular-glossiness workflow",
    "KHR_materials_transmission": "light through thin surfaces, drawn over a mip-mapped copy of the opaque frame",
    "KHR_materials_volume": "refraction through a medium of a thickness, with Beer-Lambert attenuation",
    "KHR_materials_dispersion": "a per-channel ior from the Abbe number, through a volume",
    "KHR_materials_diffuse_transmission": "light scattered through thin surfaces, lit from behind, in every lighting path",
    "KHR_materials_variants": "material variants (viewer render --variant NAME, the panel, viewer info)",
    "KHR_xmp_json_ld": "metadata: title, creator and licence in viewer info",
}
# A texture's image sources in the order they are tried: compressed first, the core `source`
# last (the spec's fallback for a viewer that cannot read the extension's image).
TRIANGLES, TRIANGLE_STRIP, TRIANGLE_FAN = 4, 5, 6
MODE_NAMES = {0: "points", 1: "lines", 2: "line loops", 3: "line strips"}
# glTF's texture slots -> the Material field that holds the texture and the slot's name there.
WEIGHT_SUM_TOLERANCE = 1e-3  # rows further from 1 are counted as repaired (all are renormalised)
INSTANCING = "EXT_mesh_gpu_instancing"
MAX_INSTANCES = 1 << 20  # per node: the viewer's instance tables are measured to 100,000 (viewer bench frame)


def check_extensions(doc: GltfDocument, warnings: list[str]) -> dict[str, str]:
    """extensionsUsed -> "supported" or "ignored"; a required one that is not implemented fails."""
    required = doc.tree.get("extensionsRequired", [])
    used = doc.tree.get("extensionsUsed", [])
    missing = list(dict.fromkeys(str(e) for e in required if e not in SUPPORTED_EXTENSIONS))
    if missing:
        doc.refuse(f"requires the extension{'s' if len(missing) > 1 else ''} {', '.join(missing)}, which the viewer "
                   f"does not implement (it implements {', '.join(sorted(SUPPORTED_EXTENSIONS))})")
    out = {}
    for e in used:
        out[str(e)] = "supported" if e in SUPPORTED_EXTENSIONS else "ignored"
        if e not in SUPPORTED_EXTENSIONS:
            warnings.append(f"extension {e} is not implemented: drawn as if it were absent")
    return out


# ---- geometry -------------------------------------------------------------------------------


def triangles(indices: np.ndarray, mode: int) -> np.ndarray:
    """(F, 3) corners of a triangle list, strip or fan, each triangle wound as the spec says."""
    n = len(indices)
    if mode == TRIANGLES:
        return indices[: n - n % 3].reshape(-1, 3)
    if n < 3:
        return np.zeros((0, 3), dtype=indices.dtype)
    k = np.arange(n - 2)
    if mode == TRIANGLE_STRIP:  # every other triangle swaps its first two corners to keep the winding
        even = (k % 2) == 0
        a = np.where(even, indices[k], indices[k + 1])
        b = np.where(even, indices[k + 1], indices[k])
        return np.stack([a, b, indices[k + 2]], axis=1)
    return np.stack([np.full(n - 2, indices[0]), indices[k + 1], indices[k + 2]], axis=1)  # fan


class PrimitiveReader:
    """One primitive's vertex data, every attribute checked against the POSITION count. An
    optional attribute that cannot be read is dropped with one warning; POSITION and the
    indices cannot be dropped (Broken)."""

    def __init__(self, doc: GltfDocument, mesh: int, prim: int, p: dict, warnings: list[str]):
        self.doc, self.p, self.warnings = doc, p, warnings
        self.where = f"/meshes/{mesh}/primitives/{prim}"
        self.attrs = p["attributes"]
        ext = p.get("extensions") or {}
        self.draco = self._draco(ext[DRACO]) if DRACO in ext else None
        self.positions = self._read("POSITION", self.attrs, f"{self.where}/attributes/POSITION")
        self.count = len(self.positions)
        if self.positions.shape[1] != 3:
            raise Broken(f"{self.where}/attributes/POSITION", "is not VEC3")

    def _draco(self, ext) -> DracoPrimitive | None:
        """The decoded Draco mesh; where it cannot be decoded and the extension is not required,
        the file's uncompressed accessors (the spec's fallback), if it has them."""
        try:
            return DracoPrimitive(self.doc, self.where, ext, self.attrs)
        except Broken as exc:
            plain = all(isinstance(self.doc.list("accessors")[a], dict) and "bufferView" in self.doc.list("accessors")[a]
                        for a in self.attrs.values() if isinstance(a, int) and 0 <= a < len(self.doc.list("accessors")))
            if DRACO in self.doc.tree.get("extensionsRequired", []) or not plain:
                raise
            self.warnings.append(f"{self.where}/extensions/{DRACO} skipped (its uncompressed accessors are drawn): {exc}")
            return None

    def _read(self, name: str, holder: dict, where: str) -> np.ndarray:
        if self.draco is not None and holder is self.attrs and self.draco.has(name):
            return self.draco.attribute(name)
        return self.doc.accessor(self.doc.checks.index(where, holder[name], "accessors"))

    def attribute(self, name: str, widths: tuple[int, ...], source: dict | None = None, where: str | None = None,
                  optional: bool = True):
        holder = self.attrs if source is None else source
        if name not in holder:
            return None
        label = where or f"{self.where}/attributes/{name}"
        try:
            a = self._read(name, holder, label)
            if a.shape[1] not in widths:
                raise Broken(label, f"has {a.shape[1]} components, not {' or '.join(map(str, widths))}")
            if len(a) != self.count:
                raise Broken(label, f"has {len(a)} values, POSITION has {self.count}")
        except Broken as exc:
            if not optional:
                raise
            self.warnings.append(f"{label} skipped: {exc}")
            return None
        return a

    def uvs(self, k: int):
        uv = self.attribute(f"TEXCOORD_{k}", (2,))
        if uv is not None:
            uv = uv.copy()
            uv[:, 1] = 1.0 - uv[:, 1]  # glTF's v runs down the image; ours up
        return uv

    def colors(self):
        c = self.attribute("COLOR_0", (3, 4))
        if c is not None and c.shape[1] == 3:
            c = np.concatenate([c, np.ones((len(c), 1))], axis=1)
        return c

    def morph_deltas(self) -> np.ndarray | None:
        """(N, T, 3, 3) position, normal and tangent deltas of the targets, or None (also where
        one of them cannot be read: the mesh is then drawn unmorphed, with a warning)."""
        try:
            targets = items(f"{self.where}/targets", self.p.get("targets", []))
            if not targets:
                return None
            if self.count * len(targets) * 72 > MAX_DERIVED_BYTES:
                raise Broken(f"{self.where}/targets", f"{len(targets)} targets of {self.count} vertices would need "
                             f"{self.count * len(targets) * 72 >> 20} MiB, more than {MAX_DERIVED_BYTES >> 20}")
            out = np.zeros((self.count, len(targets), 3, 3))
            for t, target in enumerate(targets):
                for k, name in enumerate(("POSITION", "NORMAL", "TANGENT")):
                    where = f"{self.where}/targets/{t}/{name}"
                    d = self.attribute(name, (3,), obj(f"{self.where}/targets/{t}", target, False), where, optional=False)
                    if d is not None:
                        if not np.all(np.isfinite(d)):
                            raise Broken(where, "holds non-finite values")
                        out[:, t, k] = d
        except Broken as exc:
            self.warnings.append(f"{self.where}/targets skipped (drawn unmorphed): {exc}")
            return None
        return out

    def skin(self, joints: int, repairs: Counter) -> tuple[np.ndarray, np.ndarray] | None:
        """(N, 4 S) joint indices and weights for a skin of `joints` joints, repaired: indices past
        the skin lose their weight, negative weights become 0, rows are renormalised to sum to 1
        and a row without weight is bound to its first joint."""
        sets = []
        for k in (0, 1):
            j = self.attribute(f"JOINTS_{k}", (4,))
            w = self.attribute(f"WEIGHTS_{k}", (4,))
            if j is None or w is None:
                break
            sets.append((j, w))
        if not sets:
            return None
        j = np.concatenate([s[0] for s in sets], axis=1)
        w = np.concatenate([s[1] for s in sets], axis=1)
        if not (np.all(np.isfinite(j)) and np.all(np.isfinite(w))):
            self.warnings.append(f"{self.where}: JOINTS or WEIGHTS hold non-finite values: drawn unskinned")
            return None
        outside = (j < 0) | (j >= joints) | (j != np.round(j))
        dropped = (outside & (w != 0)).any(axis=1)
        repairs["skinned vertices with joint indices beyond the skin (weights dropped)"] += int(dropped.sum())
        off = np.abs(np.maximum(w, 0.0).sum(axis=1) - 1.0) > WEIGHT_SUM_TOLERANCE  # as the file has them
        w = np.where(outside, 0.0, np.maximum(w, 0.0))
        j = np.where(outside, 0, j).astype(np.int64)
        total = w.sum(axis=1)
        repairs["skinned vertices whose weights did not sum to 1 (renormalised)"] += int((off & ~dropped & (total > 0)).sum())
        empty = total <= 0.0
        repairs["skinned vertices without weight (bound to their first joint)"] += int(empty.sum())
        w[empty] = 0.0
        w[empty, 0] = 1.0
        return j, w / w.sum(axis=1, keepdims=True)

    def corners(self) -> np.ndarray | None:
        mode = self.p.get("mode", TRIANGLES)
        if mode not in (TRIANGLES, TRIANGLE_STRIP, TRIANGLE_FAN):
            return None
        if self.draco is not None:
            idx = self.draco.indices
        elif "indices" in self.p:
            idx = self.doc.accessor(self.p["indices"])
            if idx.shape[1] != 1 or self.doc.list("accessors")[self.p["indices"]]["componentType"] not in (5121, 5123, 5125):
                raise Broken(f"{self.where}/indices", "is not a SCALAR accessor of unsigned integers")
            idx = idx[:, 0].astype(np.int64)
        else:
            idx = np.arange(self.count, dtype=np.int64)
        return triangles(idx, mode)


def _morph_weights(values, targets: int, where: str, warnings: list[str]) -> tuple:
    if values is None:
        return (0.0,) * targets
    w = tuple(finite(v) for v in values) if isinstance(values, list) else (None,)
    if any(v is None for v in w):
        warnings.append(f"{where}/weights skipped (zeros are used): not a list of finite numbers")
        return (0.0,) * targets
    if len(w) != targets:
        warnings.append(f"{where} has {len(w)} morph weights for {targets} targets: "
                        + ("the rest are 0" if len(w) < targets else "the extra ones are ignored"))
        w = (w + (0.0,) * targets)[:targets]
    return w


def _skin(doc: GltfDocument, index: int, warnings: list[str]) -> Skin:
    s = doc.checks.skin(index)
    joints = tuple(int(j) for j in s["joints"])
    if "inverseBindMatrices" not in s:
        warnings.append(f"/skins/{index} has no inverseBindMatrices: identity matrices are used (the glTF default)")
        ibm = np.tile(np.eye(4), (len(joints), 1, 1))
    else:
        a = doc.accessor(s["inverseBindMatrices"])
        if a.shape[1] != 16 or not np.all(np.isfinite(a)):
            raise Broken(f"/skins/{index}/inverseBindMatrices", "is not a list of finite MAT4")
        ibm = a.reshape(-1, 4, 4).transpose(0, 2, 1)  # column-major in the file
        if len(ibm) != len(joints):
            warnings.append(f"/skins/{index} has {len(ibm)} inverse bind matrices for {len(joints)} joints: "
                            + ("identity for the rest" if len(ibm) < len(joints) else "the extra ones are ignored"))
            ibm = np.concatenate([ibm, np.tile(np.eye(4), (max(len(joints) - len(ibm), 0), 1, 1))])[: len(joints)]
    return Skin(joints, np.ascontiguousarray(ibm), str(s.get("name", f"skin {index}")))


def _instancing(doc: GltfDocument, node: int, n: dict, warnings: list[str]) -> np.ndarray | None:
    """EXT_mesh_gpu_instancing: (K, 4, 4) per-instance transforms in the node's frame, or None
    (no extension; or it cannot be read: drawn once, with a warning)."""
    ext = (n.get("extensions") or {}).get(INSTANCING)
    if ext is None:
        return None
    where = f"/nodes/{node}/extensions/{INSTANCING}"
    try:
        attrs = obj(f"{where}/attributes", obj(where, ext, False).get("attributes"), False)
        parts, count = {}, None
        for name, width in (("TRANSLATION", 3), ("ROTATION", 4), ("SCALE", 3)):
            if name not in attrs:
                continue
            a = doc.accessor(doc.checks.index(f"{where}/attributes/{name}", attrs[name], "accessors"))
            if a.shape[1] != width or not np.all(np.isfinite(a)):
                raise Broken(f"{where}/attributes/{name}", f"is not finite VEC{width}")
            if count is not None and len(a) != count:
                raise Broken(f"{where}/attributes/{name}", f"has {len(a)} instances, another attribute {count}")
            parts[name], count = a, len(a)
        if count is None:
            raise Broken(f"{where}/attributes", "has no TRANSLATION, ROTATION or SCALE")
    except Broken as exc:
        warnings.append(f"{where} skipped (the mesh is drawn once): {exc}")
        return None
    if count > MAX_INSTANCES:
        warnings.append(f"{where} skipped (the mesh is drawn once): {count} instances, more than the {MAX_INSTANCES} one node may have")
        return None
    t = parts.get("TRANSLATION", np.zeros((count, 3)))
    r = parts.get("ROTATION", np.tile([0.0, 0.0, 0.0, 1.0], (count, 1)))
    s = parts.get("SCALE", np.ones((count, 3)))
    return transforms.trs_many(t, r, s)


def load_gltf(doc: GltfDocument, warnings: list[str]) -> Scene:
    path = doc.path
    scene = Scene(name=path.name, source=path, warnings=warnings)
    scene.extensions = check_extensions(doc, warnings)
    scene.variants = variant_names(doc, warnings)
    repairs: Counter = Counter()
    materials = Materials(doc, scene, warnings)
    tree = node_tree(doc, warnings)
    graph = tree.graph
    rest = graph.world_rest()
    scene.node_graph = graph
    skins: dict[int, int | None] = {}  # file skin -> scene.skins (None: broken)
    built: dict[tuple, tuple[int, np.ndarray] | None] = {}
    geometry = broken = 0
    first_problem = None
    for node in tree.order:
        n = doc.list("nodes")[node]
        try:
            mi = doc.checks.node_reference(node, "mesh", "meshes")
            if mi is None:
                continue
            m = doc.checks.mesh(mi)
        except Broken as exc:
            warnings.append(f"/nodes/{node}/mesh skipped: {exc}")
            broken, first_problem = broken + 1, first_problem or str(exc)
            continue
        skin = _node_skin(doc, node, skins, scene, warnings)
        targets = max((len(p.get("targets", [])) for p in m["primitives"] if isinstance(p, dict)
                       and isinstance(p.get("targets", []), list)), default=0)
        node_weights = _morph_weights(n["weights"], targets, f"/nodes/{node}", warnings) if "weights" in n else None
        instanced = _instancing(doc, node, n, warnings)
        for pi in range(len(m["primitives"])):
            key = (mi, pi, None if skin is None else len(scene.skins[skin].joints))
            if key not in built:
                try:
                    p = doc.checks.primitive(mi, pi)
                    built[key] = _primitive(doc, mi, pi, p, materials, key[2], targets, scene, repairs, warnings)
                    geometry += built[key] is not None
                except Broken as exc:
                    warnings.append(f"/meshes/{mi}/primitives/{pi} skipped: {exc}")
                    if not isinstance(exc, Absent):
                        broken, first_problem = broken + 1, first_problem or str(exc)
                    built[key] = None
            if built[key] is None:
                continue
            mesh_index, centre = built[key]
            mesh = scene.meshes[mesh_index]
            label = str(n.get("name", node))
            if skin is not None and mesh.skinned:
                scene.instances.append(Instance(mesh_index, np.eye(4), label, gltf_node=node, skin=skin, gltf_mesh=mi,
                                                morph_weights=node_weights))
                continue
            if skin is not None and not mesh.skinned:
                warnings.append(f"/nodes/{node} has a skin but /meshes/{mi}/primitives/{pi} has no JOINTS_0/WEIGHTS_0: "
                                "drawn unskinned")
            if instanced is None:
                offset = transforms.translation(centre)
                scene.instances.append(Instance(mesh_index, rest[node] @ offset, label, gltf_node=node, offset=offset,
                                                gltf_mesh=mi, morph_weights=node_weights))
                continue
            offsets = instanced @ transforms.translation(centre)  # all of a node's instances at once
            worlds = rest[node] @ offsets
            scene.instances.extend(Instance(mesh_index, worlds[k], f"{label} #{k}", gltf_node=node, offset=offsets[k],
                                            gltf_mesh=mi, morph_weights=node_weights) for k in range(len(offsets)))
    if broken and not geometry:
        doc.refuse(f"has no readable geometry ({broken} mesh{'es' if broken > 1 else ''} or primitive"
                   f"{'s' if broken > 1 else ''} skipped; the first: {first_problem})")
    for what, count in repairs.items():  # skin repairs change the pose: said at every load, not only by `info`
        if count and what.startswith("skinned vertices"):
            warnings.append(f"{count} {what}")
    scene.repairs.update({k: v for k, v in repairs.items() if v and not k.startswith("skinned vertices")})
    if not scene.instances:
        warnings.append("the scene has no triangles to draw: only the background is rendered")
    if not scene.materials:
        scene.materials.append(Material())
    scene.lights = gltf_extras.lights(doc, tree.order, rest, warnings)
    scene.cameras = file_cameras(doc, tree.order, warnings)
    played = gltf_extras.channels(doc, 0, warnings) if doc.list("animations") else []
    graph.channels = [c for c in played if isinstance(c, Channel)]
    graph.properties = _properties([c for c in played if isinstance(c, PropertyChannel)], materials)
    graph.visible = _visibility(doc, tree.order, warnings)
    joints = {j for s in scene.skins for j in s.joints}
    scene.animations = gltf_extras.animation_infos(doc, joints, played, warnings)
    if len(scene.animations) > 1:
        warnings.append(f"{len(scene.animations)} animations: playing the first ('{scene.animations[0].name}')")
    scene.decode_seconds = dict(doc.decode_seconds)
    scene.metadata = asset_metadata(doc.tree)
    return scene


def _properties(channels: list[PropertyChannel], materials: "Materials") -> list[PropertyChannel]:
    """Animated properties as the scene holds them: a material's channels retargeted to the scene
    material made from it (those of materials nothing draws are dropped)."""
    out = []
    for c in channels:
        if c.target.kind in ("material", "texture_transform"):
            if c.target.index not in materials.index:
                continue
            c = PropertyChannel(replace(c.target, index=materials.index[c.target.index]), c.sampler)
        out.append(c)
    return out


VARIANTS = "KHR_materials_variants"


def variant_names(doc: GltfDocument, warnings: list[str]) -> list[str]:
    """The file's KHR_materials_variants, by name (a broken list: none, with a warning)."""
    ext = (doc.tree.get("extensions") or {}).get(VARIANTS)
    if ext is None:
        return []
    try:
        variants = items(f"/extensions/{VARIANTS}/variants", obj(f"/extensions/{VARIANTS}", ext, False).get("variants", []))
        return [str(obj(f"/extensions/{VARIANTS}/variants/{k}", v, False).get("name", f"variant {k}"))
                for k, v in enumerate(variants)]
    except Broken as exc:
        warnings.append(f"/extensions/{VARIANTS} skipped: {exc}")
        return []


def _variant_materials(doc: GltfDocument, p: dict, where: str, materials: Materials, warnings: list[str]) -> dict:
    """A primitive's KHR_materials_variants mappings: variant index -> scene material (read now,
    as a variant may be selected at any time); a broken mapping is skipped with a warning."""
    ext = (p.get("extensions") or {}).get(VARIANTS)
    if ext is None:
        return {}
    count = len(materials.scene.variants)
    out = {}
    try:
        mappings = items(f"{where}/extensions/{VARIANTS}/mappings", obj(f"{where}/extensions/{VARIANTS}", ext, False).get("mappings", []))
    except Broken as exc:
        warnings.append(f"{where}/extensions/{VARIANTS} skipped: {exc}")
        return {}
    for k, m in enumerate(mappings):
        at = f"{where}/extensions/{VARIANTS}/mappings/{k}"
        try:
            m = obj(at, m, False)
            chosen = list(items(f"{at}/variants", m.get("variants")))
            bad = [v for v in chosen if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v < count]
            if bad:
                raise Broken(f"{at}/variants", f"{bad[0]!r} is not an index into the file's {count} variants")
            material = materials.scene_index(m.get("material"), at)
        except Broken as exc:
            warnings.append(f"{at} skipped: {exc}")
            continue
        for v in chosen:
            out[v] = material
    return out


def _visibility(doc: GltfDocument, nodes: list[int], warnings: list[str]) -> dict[int, bool]:
    """KHR_node_visibility's flags of the scene's nodes: those that are false (a bad one is visible)."""
    out = {}
    for i in nodes:
        ext = (doc.list("nodes")[i].get("extensions") or {}).get(VISIBILITY)
        if ext is not None and not isinstance(ext, dict):
            warnings.append(f"/nodes/{i}/extensions/{VISIBILITY}: is not an object: visible")
        if not isinstance(ext, dict) or "visible" not in ext:
            continue
        if not isinstance(ext["visible"], bool):
            warnings.append(f"/nodes/{i}/extensions/{VISIBILITY}/visible: {ext['visible']!r} is not true or false: visible")
        elif not ext["visible"]:
            out[i] = False
    return out


def _node_skin(doc: GltfDocument, node: int, skins: dict, scene: Scene, warnings: list[str]) -> int | None:
    """The scene skin of a node (read the first time a node uses it), or None: no skin, or a
    broken one (the mesh is then drawn in its bind pose)."""
    try:
        si = doc.checks.node_reference(node, "skin", "skins")
    except Broken as exc:
        warnings.append(f"/nodes/{node}/skin skipped (drawn in the bind pose): {exc}")
        return None
    if si is None:
        return None
    if si not in skins:
        try:
            scene.skins.append(_skin(doc, si, warnings))
            skins[si] = len(scene.skins) - 1
        except Broken as exc:
            warnings.append(f"/skins/{si} skipped (its meshes are drawn in the bind pose): {exc}")
            skins[si] = None
    return skins[si]


def _primitive(doc: GltfDocument, mi: int, pi: int, p: dict, materials: Materials, skin_joints: int | None,
               targets: int, scene: Scene, repairs: Counter, warnings: list[str]) -> tuple[int, np.ndarray] | None:
    """Build one primitive's Mesh into scene.meshes: (its index, the centre it was moved by);
    None where it draws no triangles (points, lines, no POSITION); Broken where it cannot be read."""
    name = str(doc.list("meshes")[mi].get("name", f"mesh {mi}"))
    label = name if len(doc.list("meshes")[mi]["primitives"]) == 1 else f"{name} #{pi}"
    mode = p.get("mode", TRIANGLES)
    if mode in MODE_NAMES:
        warnings.append(f"/meshes/{mi}/primitives/{pi} ('{label}') skipped: {MODE_NAMES[mode]} are not drawn")
        return None
    if "POSITION" not in p["attributes"]:  # the spec: a client should skip such a primitive
        warnings.append(f"/meshes/{mi}/primitives/{pi} has no POSITION: not drawn")
        return None
    r = PrimitiveReader(doc, mi, pi, p, warnings)
    corners = r.corners()
    extras = {}
    for key, value in (("uvs1", r.uvs(1)), ("colors", r.colors())):
        if value is not None:
            extras[key] = value
    skinned = r.skin(skin_joints, repairs) if skin_joints is not None else None
    if skinned is not None:
        extras["joints"], extras["skin_weights"] = skinned
    deltas = r.morph_deltas()
    if deltas is not None and deltas.shape[1] < targets:  # primitives of one mesh must agree; pad
        deltas = np.concatenate([deltas, np.zeros((r.count, targets - deltas.shape[1], 3, 3))], axis=1)
    if deltas is not None:
        extras["morph_deltas"] = deltas
    deforms = skinned is not None or deltas is not None
    normals = r.attribute("NORMAL", (3,))
    material = materials.scene_index(p.get("material"), f"/meshes/{mi}/primitives/{pi}")
    mesh = build_mesh(label, r.positions, corners, normals, r.uvs(0), r.attribute("TANGENT", (4,)), material,
                      repairs, "flat", extras, keep_degenerate=deforms)
    if mesh.triangle_count == 0:
        warnings.append(f"/meshes/{mi}/primitives/{pi} ('{label}') skipped: no valid triangles")
        return None
    if deltas is not None:
        mesh.morph_weights = _morph_weights(doc.list("meshes")[mi].get("weights"), deltas.shape[1],
                                            f"/meshes/{mi}", warnings)
    mesh.flat_normals = normals is None and deforms
    mesh.variant_materials = _variant_materials(doc, p, f"/meshes/{mi}/primitives/{pi}", materials, warnings)
    centre = np.zeros(3)
    if skinned is None:  # a skinned mesh stays in bind-pose coordinates: its joints place it
        lo, hi = mesh.local_bounds()
        centre = (lo + hi) / 2.0
        mesh.positions = (mesh.positions.astype(np.float64) - centre).astype(np.float32)
    scene.meshes.append(mesh)
    return len(scene.meshes) - 1, centre
