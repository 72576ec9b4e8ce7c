"""A glTF 2.0 document -> the scene model (viewer.scene.model), read by the project itself.

Everything the spec puts in a file that changes what is drawn is read here: every primitive
mode that makes triangles (lists, strips, fans; indexed or not), sparse and normalised
accessors, TEXCOORD_0/1, COLOR_0, TANGENT, skins (JOINTS_n/WEIGHTS_n and inverse bind matrices),
morph targets (POSITION, NORMAL and TANGENT deltas, default weights), materials with per-texture
samplers, UV sets and KHR_texture_transform, cameras, and the node tree of the file's scene.
Extensions in `extensionsRequired` that are not implemented refuse the file; unknown entries
of `extensionsUsed` are named in one warning each.

Conventions on the way in: UVs are flipped to v = 0 at the bottom (textures are uploaded
flipped to match), and a texture transform is conjugated into that convention. A mesh that
does not deform is stored relative to its centre (so float32 keeps its precision far from the
origin) and its instances carry the centre in their matrix; a skinned mesh keeps its bind-pose
coordinates, because its joints place it.
"""

from __future__ import annotations

import io
from collections import Counter

import numpy as np
from PIL import Image

from viewer.scene import gltf_extras, transforms
from viewer.scene.cameras import file_cameras
from viewer.scene.geometry import build_mesh
from viewer.scene.gltf_json import GltfDocument
from viewer.scene.model import (MAG_FILTERS, MIN_FILTERS, WRAP_MODES, Instance, Material, Sampler, Scene, Skin,
                                Texture)
from viewer.scene.placeholders import PLACEHOLDERS, image_problem

# What the loader implements; anything else in extensionsRequired refuses the file.
SUPPORTED_EXTENSIONS = {
    "KHR_lights_punctual": "point, spot and directional lights",
    "KHR_materials_emissive_strength": "emission above 1",
    "KHR_texture_transform": "UV offset, rotation, scale and texCoord per texture",
    "KHR_mesh_quantization": "integer and normalised vertex attributes",
}
TRIANGLES, TRIANGLE_STRIP, TRIANGLE_FAN = 4, 5, 6
MODE_NAMES = {0: "points", 1: "lines", 2: "line loops", 3: "line strips"}
# glTF's texture slots -> the Material field that holds the texture and the slot's name there.
SLOTS = ((("pbrMetallicRoughness", "baseColorTexture"), "base_color"),
         (("pbrMetallicRoughness", "metallicRoughnessTexture"), "metallic_roughness"),
         ((None, "normalTexture"), "normal"), ((None, "occlusionTexture"), "occlusion"),
         ((None, "emissiveTexture"), "emissive"))
PLACEHOLDER_SLOT = {"base_color": "baseColor", "metallic_roughness": "metallicRoughness", "normal": "normal",
                    "occlusion": "occlusion", "emissive": "emissive"}
WEIGHT_SUM_TOLERANCE = 1e-3  # rows further from 1 are counted as repaired (all are renormalised)


def check_extensions(doc: GltfDocument, warnings: list[str]) -> dict[str, str]:
    """extensionsUsed -> "supported" or "ignored"; a required one that is not implemented fails."""
    required = doc.tree.get("extensionsRequired", [])
    used = doc.tree.get("extensionsUsed", [])
    if not isinstance(required, list) or not isinstance(used, list):
        doc.fail("extensionsRequired and extensionsUsed must be lists")
    missing = [str(e) for e in required if e not in SUPPORTED_EXTENSIONS]
    if missing:
        doc.fail(f"requires the extension{'s' if len(missing) > 1 else ''} {', '.join(missing)}, which the viewer "
                 f"does not implement (it implements {', '.join(sorted(SUPPORTED_EXTENSIONS))})")
    out = {}
    for e in used:
        out[str(e)] = "supported" if e in SUPPORTED_EXTENSIONS else "ignored"
        if e not in SUPPORTED_EXTENSIONS:
            warnings.append(f"extension {e} is not implemented: drawn as if it were absent")
    return out


class Images:
    """Decoded images by index; a missing or unreadable one becomes its slot's placeholder."""

    def __init__(self, doc: GltfDocument, warnings: list[str]):
        self.doc, self.warnings = doc, warnings
        self._pixels: dict[int, np.ndarray] = {}

    def pixels(self, index: int, slot: str) -> np.ndarray:
        if index not in self._pixels:
            data = self.doc.image_bytes(index)
            problem = image_problem(data)
            if problem:
                name = PLACEHOLDER_SLOT[slot]
                im = self.doc.list("images")[index]
                label = im.get("uri", f"bufferView {im.get('bufferView')}")
                self.warnings.append(f"image {index} ('{str(label)[:40]}') {problem}: a {name} placeholder is used")
                data = PLACEHOLDERS[name]
            with Image.open(io.BytesIO(data)) as image:
                self._pixels[index] = np.ascontiguousarray(np.asarray(image.convert("RGBA"), dtype=np.uint8))
        return self._pixels[index]


def _sampler(doc: GltfDocument, index: int | None) -> Sampler:
    if index is None:
        return Sampler()
    s = doc.list("samplers")[index]
    values = {}
    for key, field_name, allowed in (("wrapS", "wrap_s", WRAP_MODES), ("wrapT", "wrap_t", WRAP_MODES),
                                     ("minFilter", "min_filter", MIN_FILTERS), ("magFilter", "mag_filter", MAG_FILTERS)):
        if key in s:
            if s[key] not in allowed:
                doc.fail(f"samplers[{index}].{key}: {s[key]!r} is not one of {', '.join(map(str, allowed))}")
            values[field_name] = int(s[key])
    return Sampler(**values)


def _uv_transform(doc: GltfDocument, info: dict, where: str) -> tuple[int, np.ndarray | None]:
    """(UV set, 3x3 matrix in the mesh's v-up convention or None) of a textureInfo."""
    uv_set = int(info.get("texCoord", 0))
    ext = info.get("extensions", {}).get("KHR_texture_transform") if isinstance(info.get("extensions"), dict) else None
    if not isinstance(ext, dict):
        return uv_set, None
    try:
        offset = np.asarray(ext.get("offset", (0.0, 0.0)), dtype=np.float64).reshape(2)
        scale = np.asarray(ext.get("scale", (1.0, 1.0)), dtype=np.float64).reshape(2)
        rotation = float(ext.get("rotation", 0.0))
    except (TypeError, ValueError):
        doc.fail(f"{where}.extensions.KHR_texture_transform has a bad offset, scale or rotation")
    if not (np.all(np.isfinite(offset)) and np.all(np.isfinite(scale)) and np.isfinite(rotation)):
        doc.fail(f"{where}.extensions.KHR_texture_transform has a non-finite value")
    if "texCoord" in ext:
        uv_set = int(ext["texCoord"])
    c, s = np.cos(rotation), np.sin(rotation)
    # The extension's matrix, T * R * S, acts on glTF UVs (v down the image) ...
    m = np.array([[1.0, 0.0, offset[0]], [0.0, 1.0, offset[1]], [0.0, 0.0, 1.0]]) \
        @ np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]]) @ np.diag([scale[0], scale[1], 1.0])
    flip = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 1.0], [0.0, 0.0, 1.0]])  # v -> 1 - v, its own inverse
    return uv_set, flip @ m @ flip  # ... and is conjugated into v up


def _material(doc: GltfDocument, index: int, m: dict, images: Images, textures: dict[int, Texture]) -> Material:
    pbr = m.get("pbrMetallicRoughness", {})
    ext = m.get("extensions", {}) if isinstance(m.get("extensions"), dict) else {}
    mat = Material(
        name=str(m.get("name", f"material {index}")),
        base_color=tuple(float(c) for c in pbr.get("baseColorFactor", (1.0, 1.0, 1.0, 1.0))),
        metallic=float(pbr.get("metallicFactor", 1.0)),
        roughness=float(pbr.get("roughnessFactor", 1.0)),
        emissive=tuple(float(c) for c in m.get("emissiveFactor", (0.0, 0.0, 0.0))),
        emissive_strength=float(ext.get("KHR_materials_emissive_strength", {}).get("emissiveStrength", 1.0)),
        alpha_mode=str(m.get("alphaMode", "OPAQUE")),
        alpha_cutoff=float(m.get("alphaCutoff", 0.5)),
        double_sided=bool(m.get("doubleSided", False)),
    )
    for (group, key), slot in SLOTS:
        info = (pbr if group else m).get(key)
        if info is None:
            continue
        where = f"materials[{index}].{key}"
        t = info["index"]
        if t not in textures:
            tex = doc.list("textures")[t]
            source = tex.get("source")
            if source is None:  # an extension's image (e.g. KHR_texture_basisu) that we cannot read
                continue
            textures[t] = Texture(str(tex.get("name", f"texture {t}")), images.pixels(source, slot),
                                  _sampler(doc, tex.get("sampler")))
        setattr(mat, f"{slot}_texture", textures[t])
        uv_set, matrix = _uv_transform(doc, info, where)
        if uv_set not in (0, 1):
            doc.fail(f"{where}: texCoord {uv_set} is not read (only TEXCOORD_0 and TEXCOORD_1 are)")
        if uv_set:
            mat.uv_sets[slot] = uv_set
        if matrix is not None:
            mat.uv_transforms[slot] = matrix
        if slot == "normal":
            mat.normal_scale = float(info.get("scale", 1.0))
        if slot == "occlusion":
            mat.occlusion_strength = float(info.get("strength", 1.0))
    return mat


def default_material() -> Material:
    """The material of a primitive without one, as glTF 2.0 defines it (3.9.6)."""
    return Material(name="default", base_color=(1.0, 1.0, 1.0, 1.0), metallic=1.0, roughness=1.0)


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
    """One primitive's vertex data, every attribute checked against the POSITION count."""

    def __init__(self, doc: GltfDocument, mesh: int, prim: int, p: dict):
        self.doc, self.p = doc, p
        self.where = f"meshes[{mesh}].primitives[{prim}]"
        self.attrs = p["attributes"]
        self.positions = doc.accessor(self.attrs["POSITION"])
        self.count = len(self.positions)
        if self.positions.shape[1] != 3:
            doc.fail(f"{self.where}: POSITION is not VEC3")

    def attribute(self, name: str, widths: tuple[int, ...], source: dict | None = None, where: str | None = None):
        holder = self.attrs if source is None else source
        if name not in holder:
            return None
        a = self.doc.accessor(holder[name])
        label = where or f"{self.where}.attributes.{name}"
        if a.shape[1] not in widths:
            self.doc.fail(f"{label} has {a.shape[1]} components, not {' or '.join(map(str, widths))}")
        if len(a) != self.count:
            self.doc.fail(f"{label} has {len(a)} values, POSITION has {self.count}")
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
        """(N, T, 3, 3) position, normal and tangent deltas of the targets, or None."""
        targets = self.p.get("targets", [])
        if not targets:
            return None
        out = np.zeros((self.count, len(targets), 3, 3))
        for t, target in enumerate(targets):
            for k, name in enumerate(("POSITION", "NORMAL", "TANGENT")):
                d = self.attribute(name, (3,), target, f"{self.where}.targets[{t}].{name}")
                if d is not None:
                    if not np.all(np.isfinite(d)):
                        self.doc.fail(f"{self.where}.targets[{t}].{name} has non-finite values")
                    out[:, t, k] = d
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
            self.doc.fail(f"{self.where}: JOINTS or WEIGHTS hold non-finite values")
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
        if "indices" in self.p:
            idx = self.doc.accessor(self.p["indices"])
            if idx.shape[1] != 1 or not np.all(np.isfinite(idx)):
                self.doc.fail(f"{self.where}.indices is not a scalar accessor")
            idx = idx[:, 0].astype(np.int64)
        else:
            idx = np.arange(self.count, dtype=np.int64)
        return triangles(idx, mode)


def _morph_weights(doc: GltfDocument, values, targets: int, where: str, warnings: list[str]) -> tuple:
    if values is None:
        return (0.0,) * targets
    try:
        w = tuple(float(v) for v in values)
    except (TypeError, ValueError):
        doc.fail(f"{where}: weights must be numbers")
    if not all(np.isfinite(w)):
        doc.fail(f"{where}: weights must be finite")
    if len(w) != targets:
        warnings.append(f"{where} has {len(w)} morph weights for {targets} targets: "
                        + ("the rest are 0" if len(w) < targets else "the extra ones are ignored"))
        w = (w + (0.0,) * targets)[:targets]
    return w


def _skin(doc: GltfDocument, index: int, s: dict, warnings: list[str]) -> Skin:
    joints = tuple(int(j) for j in s.get("joints", []))
    if not joints:
        doc.fail(f"skins[{index}] has no joints")
    if "inverseBindMatrices" not in s:
        warnings.append(f"skins[{index}] has no inverseBindMatrices: identity matrices are used (the glTF default)")
        ibm = np.tile(np.eye(4), (len(joints), 1, 1))
    else:
        a = doc.accessor(s["inverseBindMatrices"])
        if a.shape[1] != 16 or not np.all(np.isfinite(a)):
            doc.fail(f"skins[{index}].inverseBindMatrices is not a list of finite MAT4")
        ibm = a.reshape(-1, 4, 4).transpose(0, 2, 1)  # column-major in the file
        if len(ibm) != len(joints):
            warnings.append(f"skins[{index}] has {len(ibm)} inverse bind matrices for {len(joints)} joints: "
                            + ("identity for the rest" if len(ibm) < len(joints) else "the extra ones are ignored"))
            ibm = np.concatenate([ibm, np.tile(np.eye(4), (max(len(joints) - len(ibm), 0), 1, 1))])[: len(joints)]
    return Skin(joints, np.ascontiguousarray(ibm), str(s.get("name", f"skin {index}")))


def _scene_nodes(doc: GltfDocument, parents: list[int]) -> list[int]:
    """The nodes of the file's scene (the `scene` it names, else the first), parents first."""
    scenes = doc.list("scenes")
    if scenes:
        roots = scenes[doc.tree.get("scene", 0)].get("nodes", [])
    else:
        roots = [i for i, p in enumerate(parents) if p == -1]
    nodes = doc.list("nodes")
    order, stack = [], list(reversed(roots))
    while stack:
        i = stack.pop()
        order.append(i)
        stack.extend(reversed(nodes[i].get("children", [])))
    return order


def load_gltf(doc: GltfDocument, warnings: list[str]) -> Scene:
    path = doc.path
    scene = Scene(name=path.name, source=path, warnings=warnings)
    scene.extensions = check_extensions(doc, warnings)
    repairs: Counter = Counter()
    images, textures = Images(doc, warnings), {}
    scene.materials = [_material(doc, i, m, images, textures) for i, m in enumerate(doc.list("materials"))]
    graph = gltf_extras.node_graph(doc, warnings)
    rest = graph.world_rest()
    scene.node_graph = graph
    scene.skins = [_skin(doc, i, s, warnings) for i, s in enumerate(doc.list("skins"))]
    nodes = doc.list("nodes")
    built: dict[tuple, tuple[int, np.ndarray] | None] = {}
    default_index = None
    for node in _scene_nodes(doc, graph.parents):
        n = nodes[node]
        if "mesh" not in n:
            continue
        mi = n["mesh"]
        m = doc.list("meshes")[mi]
        skin = n.get("skin")
        targets = max((len(p.get("targets", [])) for p in m["primitives"]), default=0)
        node_weights = _morph_weights(doc, n["weights"], targets, f"nodes[{node}]", warnings) if "weights" in n else None
        for pi, p in enumerate(m["primitives"]):
            key = (mi, pi, None if skin is None else len(scene.skins[skin].joints))
            if key not in built:
                if "material" in p:
                    mat = p["material"]
                else:
                    if default_index is None:
                        scene.materials.append(default_material())
                        default_index = len(scene.materials) - 1
                    mat = default_index
                built[key] = _primitive(doc, mi, pi, p, mat, key[2], targets, scene, repairs, warnings)
            if built[key] is None:
                continue
            mesh_index, centre = built[key]
            mesh = scene.meshes[mesh_index]
            if skin is not None and mesh.skinned:
                inst = Instance(mesh_index, np.eye(4), str(n.get("name", node)), gltf_node=node, skin=skin)
            else:
                if skin is not None and not mesh.skinned:
                    warnings.append(f"nodes[{node}] has a skin but {doc.list('meshes')[mi].get('name', f'mesh {mi}')} "
                                    f"primitive {pi} has no JOINTS_0/WEIGHTS_0: drawn unskinned")
                offset = transforms.translation(centre)
                inst = Instance(mesh_index, rest[node] @ offset, str(n.get("name", node)), gltf_node=node, offset=offset)
            inst.morph_weights = node_weights
            scene.instances.append(inst)
    for what, count in repairs.items():  # skin repairs change the pose: said at every load, not only by `info`
        if count and what.startswith("skinned vertices"):
            warnings.append(f"{count} {what}")
    scene.repairs.update({k: v for k, v in repairs.items() if v and not k.startswith("skinned vertices")})
    if not scene.instances:
        warnings.append("the scene has no triangles to draw: only the background is rendered")
    if not scene.materials:
        scene.materials.append(Material())
    scene.lights = gltf_extras.lights(doc, rest)
    scene.cameras = file_cameras(doc, warnings)
    joints = {j for s in scene.skins for j in s.joints}
    scene.animations = gltf_extras.animation_infos(doc, joints)
    if len(scene.animations) > 1:
        warnings.append(f"{len(scene.animations)} animations: playing the first ('{scene.animations[0].name}')")
    return scene


def _primitive(doc: GltfDocument, mi: int, pi: int, p: dict, material: int, skin_joints: int | None, targets: int,
               scene: Scene, repairs: Counter, warnings: list[str]) -> tuple[int, np.ndarray] | None:
    """Build one primitive's Mesh into scene.meshes: (its index, the centre it was moved by)."""
    name = str(doc.list("meshes")[mi].get("name", f"mesh {mi}"))
    label = name if len(doc.list("meshes")[mi]["primitives"]) == 1 else f"{name} #{pi}"
    mode = p.get("mode", TRIANGLES)
    if mode in MODE_NAMES:
        warnings.append(f"skipped '{label}': {MODE_NAMES[mode]} are not drawn")
        return None
    r = PrimitiveReader(doc, mi, pi, p)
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
    mesh = build_mesh(label, r.positions, corners, normals, r.uvs(0), r.attribute("TANGENT", (4,)), material,
                      repairs, "flat", extras, keep_degenerate=deforms)
    if mesh.triangle_count == 0:
        warnings.append(f"skipped '{label}': no valid triangles")
        return None
    if deltas is not None:
        mesh.morph_weights = _morph_weights(doc, doc.list("meshes")[mi].get("weights"), deltas.shape[1],
                                            f"meshes[{mi}]", warnings)
    mesh.flat_normals = normals is None and deforms
    centre = np.zeros(3)
    if skinned is None:  # a skinned mesh stays in bind-pose coordinates: its joints place it
        lo, hi = mesh.local_bounds()
        centre = (lo + hi) / 2.0
        mesh.positions = (mesh.positions.astype(np.float64) - centre).astype(np.float32)
    scene.meshes.append(mesh)
    return len(scene.meshes) - 1, centre
