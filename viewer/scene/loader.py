"""Load a scene from `demo:NAME`, a .gltf/.glb file (viewer/scene/gltf_loader.py) or an .obj
(+ .mtl) file (through trimesh).

Whatever the file holds becomes the project's own scene model (viewer.scene.model): meshes with
complete vertex data, glTF metallic-roughness materials with their textures, and instances
placed by the node hierarchy. Bad input raises SceneError naming the file and the problem.
Nothing outside the scene's folder is read: `SceneFolderResolver` refuses it.
"""

from __future__ import annotations

import io
import json
import logging
import os
import re
from collections import Counter
import struct
import warnings as py_warnings
from pathlib import Path

import numpy as np
import trimesh
from PIL import Image

from viewer.errors import SceneError
from viewer.scene import transforms
from viewer.scene.gltf_loader import load_gltf
from viewer.scene.demos import load_demo
from viewer.scene.gltf_json import GltfDocument, _split_glb
from viewer.scene.gltf_checks import MAX_FILE_BYTES, check_document
from viewer.scene.placeholders import IMAGE_SUFFIXES, PLACEHOLDERS, image_problem
from viewer.scene.uris import check_uri, file_in_folder
from viewer.scene.geometry import build_mesh
from viewer.scene.model import Instance, Material, Mesh, Scene, Texture

SUPPORTED = (".gltf", ".glb", ".obj")

log = logging.getLogger(__name__)


def load_scene(spec: str) -> Scene:
    """A scene from `demo:NAME[?options]` or a file path."""
    if spec.startswith("demo:"):
        return load_demo(spec)
    path = Path(spec)
    if not path.exists():
        raise SceneError("no such file", spec)
    if path.is_dir():
        raise SceneError("is a folder, not a scene file", spec)
    if not path.is_file():
        raise SceneError("is not a regular file", spec)
    suffix = path.suffix.lower()
    if suffix not in SUPPORTED:
        raise SceneError(f"unsupported file type '{suffix or '(none)'}' (supported: {', '.join(SUPPORTED)})", spec)
    try:
        with open(path, "rb") as fh:
            fh.read(1)
    except OSError as exc:
        raise SceneError(f"cannot be read ({exc.strerror or exc.__class__.__name__})", spec) from None
    try:
        return _load_file(path)
    except SceneError:
        raise
    except (ValueError, TypeError, IndexError, KeyError, AttributeError, OverflowError, MemoryError, RecursionError) as exc:
        if os.environ.get("VIEWER_DEBUG"):
            raise
        # Not expected (the checks before should have caught it; the fuzz tests look for this
        # message), but the user still gets one line, not a traceback.
        raise SceneError(f"could not be read: unexpected {exc.__class__.__name__} ({_short(exc)})", spec) from None


class SceneFolderResolver(trimesh.resolvers.FilePathResolver):
    """trimesh's file resolver, refusing any URI that leaves the scene's folder or the disk, and
    handing out a placeholder (with a warning) for an image that is missing or unreadable."""

    def __init__(self, source: str, warnings: list[str] | None = None):
        super().__init__(source)
        self.scene_file = source  # named in messages (file_path is its folder)
        self.warnings = warnings if warnings is not None else []
        self.refused: list[SceneError] = []  # trimesh swallows some errors (an OBJ's mtllib): re-raised after

    def get(self, name: str):
        try:
            check_uri(name, self.scene_file)
            file_in_folder(name, self.scene_file)  # and no link leads out of the folder
        except SceneError as exc:
            self.refused.append(exc)
            raise
        if not Path(name).suffix.lower() in IMAGE_SUFFIXES:
            try:
                return super().get(name)
            except Exception:
                if Path(name).suffix.lower() == ".mtl":  # trimesh would go on without a word: all grey
                    self.warnings.append(f"material library '{name[:60]}' not found: its materials are drawn grey")
                raise
        try:
            data = super().get(name)
        except Exception:  # missing: trimesh would drop the texture without a word
            data = None
        problem = image_problem(data)
        if problem:
            self.warnings.append(f"texture '{name[:60]}' {problem}: a placeholder is used")
            return PLACEHOLDERS["baseColor"]
        return data


def _load_file(path: Path) -> Scene:
    doc, warnings = _precheck(path)  # the glTF document, read once for everything below; None for OBJ
    if doc is not None:
        scene = load_gltf(doc, warnings)
        return _finish(scene)
    try:
        loaded = _trimesh_load(path, warnings, doc)
    except SceneError:
        raise
    except Exception as exc:  # trimesh raises many kinds on corrupt input; all mean the same here
        raise SceneError(f"is not a readable {path.suffix.lower()[1:].upper()} file ({_short(exc)})", str(path)) from None
    scene = Scene(name=path.name, source=path, warnings=warnings)
    repairs: Counter = Counter()
    converted: dict[str, int] = {}
    centers: dict[str, np.ndarray] = {}
    materials: dict[int, int] = {}
    textures: dict[int, Texture] = {}
    bound_texture = _obj_texture_without_mtl(path, warnings)

    for node in loaded.graph.nodes_geometry:
        matrix, geom_name = loaded.graph[node]
        geom = loaded.geometry[geom_name]
        if not isinstance(geom, trimesh.Trimesh):
            warnings.append(f"skipped '{geom_name}': {type(geom).__name__} primitives (points or lines) are not drawn")
            continue
        if geom_name not in converted:
            mat_index = _material(geom, scene, materials, textures, bound_texture)
            mesh = _mesh(geom_name, geom, mat_index, repairs, "smooth", str(path))
            if mesh is None:
                warnings.append(f"skipped '{geom_name}': no valid triangles")
                continue
            mesh, center = _recentred(mesh)
            scene.meshes.append(mesh)
            converted[geom_name] = len(scene.meshes) - 1
            centers[geom_name] = center
        world = np.asarray(matrix, dtype=np.float64) @ transforms.translation(centers[geom_name])
        scene.instances.append(Instance(converted[geom_name], world, str(node)))
    scene.repairs.update({k: v for k, v in repairs.items() if v})
    if not scene.instances:
        warnings.append("the scene has no triangles to draw: only the background is rendered")
    if not scene.materials:
        scene.materials.append(Material())
    return _finish(scene)


def _finish(scene: Scene) -> Scene:
    """What every file scene gets: the studio environment (a file says nothing of its
    surroundings; the ambient colour is its uniform stand-in), and a light rig where it has no lights."""
    scene.ambient_intensity = 0.3
    scene.environment = "studio"
    if not scene.lights:
        scene.lights = _default_rig(scene)
        scene.viewer_lights = True
    return scene


def _precheck(path: Path) -> tuple[GltfDocument | None, list[str]]:
    """Checks before anything reads the file: sizes, encodings, and for glTF the container and the
    document (viewer/scene/gltf_checks.py), so that a bad file gets a message naming its problem.
    Returns the glTF document (None for OBJ) and the warnings of what was tidied."""
    suffix = path.suffix.lower()
    size = path.stat().st_size
    if size == 0:  # one rule for every format (an empty OBJ once loaded as an empty scene)
        raise SceneError("is empty (0 bytes)", str(path))
    if size > MAX_FILE_BYTES:
        raise SceneError(f"is {size} bytes, more than the {MAX_FILE_BYTES} a scene file may have", str(path))
    data = path.read_bytes()
    if suffix == ".glb":
        if data[:4] != b"glTF":
            raise SceneError("is not a GLB file (no 'glTF' header)", str(path))
        if len(data) < 20:
            raise SceneError(f"is {len(data)} bytes: too short for a GLB header and its JSON chunk", str(path))
        version, length = struct.unpack_from("<II", data, 4)
        if version != 2:
            raise SceneError(f"is glTF version {version}; only glTF 2.0 is supported", str(path))
        if length > len(data):
            raise SceneError(f"is truncated: the header says {length} bytes, the file has {len(data)}", str(path))
        tree, binary = _split_glb(data[:length], path)
        early = check_document(tree, path, b"null" in data)  # a BIN chunk may hold the bytes by chance: then it looks
        if length < len(data):
            early.append(f"{len(data) - length} byte{'s' if len(data) - length > 1 else ''} after the GLB's "
                         f"declared {length} ignored")
        return GltfDocument(path, tree, binary), early
    elif suffix in (".gltf", ".obj"):
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise SceneError(f"is not UTF-8 text (byte {exc.start})", str(path)) from None
        if suffix == ".gltf":
            try:
                tree = json.loads(text)
            except json.JSONDecodeError as exc:
                raise SceneError(f"is not valid glTF JSON ({exc.msg} at line {exc.lineno} column {exc.colno})", str(path)) from None
            except RecursionError:
                raise SceneError("is glTF JSON nested too deeply to read", str(path)) from None
            except ValueError as exc:  # e.g. an integer literal of more digits than Python converts
                raise SceneError(f"is not glTF JSON the viewer can read ({str(exc)[:80]})", str(path)) from None
            if not isinstance(tree, dict) or not isinstance(tree.get("asset"), dict):
                raise SceneError("is not glTF: the JSON has no 'asset' object", str(path))
            early = check_document(tree, path, "null" in text)
            return GltfDocument(path, tree), early
    return None, []


def _trimesh_load(path: Path, warnings: list[str], doc: GltfDocument | None):
    resolver = SceneFolderResolver(str(path), warnings)
    # trimesh logs (and numpy warns about) every oddity it survives; keep the user's terminal to
    # our own one-liners.
    logging.getLogger("trimesh").setLevel(logging.ERROR)
    with py_warnings.catch_warnings(), np.errstate(all="ignore"):
        py_warnings.simplefilter("ignore")
        loaded = _trimesh_read(path, warnings, resolver, doc)
    if resolver.refused:
        raise resolver.refused[0]
    return loaded


def _trimesh_read(path: Path, warnings: list[str], resolver, doc: GltfDocument | None):
    text = obj_absolute_indices(path.read_bytes().decode("utf-8"))
    return trimesh.load(io.BytesIO(text.encode("utf-8")), file_type="obj", force="scene", process=False, resolver=resolver)


def obj_absolute_indices(text: str) -> str:
    """Rewrite an OBJ so that trimesh reads it right: vertex data first, then the faces with
    negative (relative) indices made absolute.

    trimesh resolves `f -4 -3 -2 -1` against the file's final vertex count instead of the
    count at that line (trimesh issue #2364), and it finds vertex lines by "\\nv " so that a
    tab after `v` hides the vertex. The Cornell box file has both and comes out scrambled.
    The OBJ spec's meaning is kept exactly."""
    counts = [0, 0, 0]  # v, vt, vn seen so far
    data: dict[str, list[str]] = {"v": [], "vt": [], "vn": []}
    rest = []
    for line in text.splitlines():
        keyword = line.split(None, 1)[0] if line.strip() else ""
        if keyword in data:
            data[keyword].append(" ".join(line.split()))  # trimesh only sees "v " with a space
            counts[("v", "vt", "vn").index(keyword)] += 1
            continue
        if keyword == "f" and "-" in line:
            corners = []
            for corner in line.split()[1:]:
                fields = corner.split("/")
                for k, value in enumerate(fields[:3]):
                    if value.startswith("-") and value[1:].isdigit():
                        fields[k] = str(counts[k] + 1 + int(value))
                corners.append("/".join(fields))
            line = "f " + " ".join(corners)
        rest.append(line)
    head = [line for line in rest if line.split(None, 1)[:1] == ["mtllib"]]
    body = [line for line in rest if line.split(None, 1)[:1] != ["mtllib"]]
    return "\n".join(head + data["v"] + data["vt"] + data["vn"] + body) + "\n"


def _short(exc: Exception) -> str:
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else exc.__class__.__name__
    return text[:120]


def _recentred(mesh: Mesh) -> tuple[Mesh, np.ndarray]:
    """Store vertices relative to the mesh's centre so float32 keeps precision far from the origin."""
    lo, hi = mesh.local_bounds()
    center = (lo + hi) / 2.0
    mesh.positions = (mesh.positions.astype(np.float64) - center).astype(np.float32)
    return mesh, center


def _mesh(name: str, geom: trimesh.Trimesh, material: int, repairs: Counter, missing_normals: str, source: str) -> Mesh | None:
    if len(geom.faces) == 0:
        return None
    v, f = np.asarray(geom.vertices), np.asarray(geom.faces)
    if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3:
        raise SceneError(f"mesh '{name[:40]}' has vertices or faces of shape {v.shape} / {f.shape}, not 3D triangles", source)
    normals = geom._cache.cache.get("vertex_normals") if hasattr(geom._cache, "cache") else None
    uv = getattr(geom.visual, "uv", None)
    return build_mesh(name, geom.vertices, geom.faces, normals, uv, None, material, repairs, missing_normals)


# ---- materials ------------------------------------------------------------------------------


def _texture(image, textures: dict[int, Texture], name: str) -> Texture | None:
    if image is None:
        return None
    key = id(image)
    if key not in textures:
        pixels = np.asarray(image.convert("RGBA"), dtype=np.uint8)
        textures[key] = Texture(name, np.ascontiguousarray(pixels))
    return textures[key]


def _material(geom, scene: Scene, cache: dict[int, int], textures: dict[int, Texture], bound_texture) -> int:
    src = getattr(geom.visual, "material", None)
    key = id(src)
    if key in cache:
        return cache[key]
    if isinstance(src, trimesh.visual.material.PBRMaterial):
        mat = _from_pbr(src, textures)
    elif isinstance(src, trimesh.visual.material.SimpleMaterial):
        mat = _from_simple(src, textures, bound_texture)
    else:
        mat = Material(name="default", base_color=(0.8, 0.8, 0.8, 1.0), roughness=0.5)
    scene.materials.append(mat)
    cache[key] = len(scene.materials) - 1
    return cache[key]


def _from_pbr(m, textures) -> Material:
    """trimesh's PBRMaterial -> Material, with glTF's defaults where a value is absent."""
    base = m.baseColorFactor
    base = tuple(float(c) / 255.0 for c in base) if base is not None else (1.0, 1.0, 1.0, 1.0)
    emissive = m.emissiveFactor
    emissive = tuple(float(c) for c in emissive) if emissive is not None else (0.0, 0.0, 0.0)
    name = m.name or "material"
    return Material(
        name=name,
        base_color=base,
        base_color_texture=_texture(m.baseColorTexture, textures, f"{name}.baseColor"),
        metallic=1.0 if m.metallicFactor is None else float(m.metallicFactor),
        roughness=1.0 if m.roughnessFactor is None else float(m.roughnessFactor),
        metallic_roughness_texture=_texture(m.metallicRoughnessTexture, textures, f"{name}.metallicRoughness"),
        normal_texture=_texture(m.normalTexture, textures, f"{name}.normal"),
        occlusion_texture=_texture(m.occlusionTexture, textures, f"{name}.occlusion"),
        emissive=emissive if m.emissiveTexture is not None or any(emissive) else (0.0, 0.0, 0.0),
        emissive_texture=_texture(m.emissiveTexture, textures, f"{name}.emissive"),
        alpha_mode=(m.alphaMode or "OPAQUE").upper(),
        alpha_cutoff=0.5 if m.alphaCutoff is None else float(m.alphaCutoff),
        double_sided=bool(m.doubleSided),
    )


def _floats(values, n: int):
    try:
        out = tuple(float(v) for v in values)[:n]
        return out if len(out) == n and all(np.isfinite(out)) else None
    except (TypeError, ValueError):
        return None


def _from_simple(m, textures, bound_texture) -> Material:
    """An OBJ/MTL material: Kd is the base colour, Ke the emission, Ns maps to roughness."""
    kw = getattr(m, "kwargs", {}) or {}
    kd = _floats(kw.get("kd", []), 3) or tuple(float(c) / 255.0 for c in m.diffuse[:3])
    ke = _floats(kw.get("ke", []), 3) or (0.0, 0.0, 0.0)
    ns = _floats([kw.get("ns", m.glossiness if m.glossiness is not None else 10.0)], 1) or (10.0,)
    image = m.image
    placeholder = image is not None and image.size == (2, 2)  # trimesh invents a 2x2 grey for OBJ without MTL
    tex = bound_texture if (placeholder or image is None) and bound_texture is not None else (
        None if placeholder else _texture(image, textures, f"{m.name}.map_Kd"))
    return Material(
        name=m.name or "obj",
        base_color=(*kd, 1.0) if tex is None else (1.0, 1.0, 1.0, 1.0),
        base_color_texture=tex,
        metallic=0.0,
        roughness=float(np.clip(np.sqrt(2.0 / (max(ns[0], 0.0) + 2.0)), 0.05, 1.0)),  # Ns < 0 is meaningless
        emissive=ke,
        double_sided=False,
    )


def _obj_texture_without_mtl(path: Path, warnings: list[str]) -> Texture | None:
    """An OBJ with UVs and no `mtllib` names no texture; bind `<name>.png` or
    `<prefix>_texture.png` beside it, as the Spot model expects."""
    try:
        head = path.read_bytes()[:1 << 20].decode("utf-8", "replace")
    except OSError:
        return None
    if re.search(r"^\s*mtllib\s", head, re.M) or not re.search(r"^\s*vt\s", head, re.M):
        return None
    stem = path.stem
    prefix = stem.split("_")[0]
    candidates = [path.with_name(stem + s) for s in IMAGE_SUFFIXES] + [path.with_name(f"{prefix}_texture{s}") for s in IMAGE_SUFFIXES]
    for c in candidates:
        if c.is_file():
            try:
                with Image.open(c) as im:
                    pixels = np.asarray(im.convert("RGBA"), dtype=np.uint8)
            except Exception:
                warnings.append(f"{c.name}: unreadable texture, drawn untextured")
                return None
            warnings.append(f"no mtllib: bound {c.name} as the base colour texture")
            return Texture(c.name, np.ascontiguousarray(pixels))
    return None


def _default_rig(scene: Scene):
    """A file without lights gets a key light and a fill, so that it is visible."""
    from viewer.scene.model import Light

    return [
        Light(type="directional", direction=(-0.45, -0.75, -0.5), color=(1.0, 0.97, 0.92), intensity=2.5, name="key"),
        Light(type="directional", direction=(0.6, -0.2, 0.75), color=(0.6, 0.7, 1.0), intensity=0.6, name="fill"),
    ]
