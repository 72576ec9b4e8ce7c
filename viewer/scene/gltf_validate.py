"""Structural checks of a glTF 2.0 document before anything reads it.

trimesh and our own readers index into the JSON freely; a file with a wrong type, an index out of
range or a size that does not fit would surface as whatever exception the reader hits first, or
as a huge allocation. Everything is checked here, first, against the glTF 2.0 schema's types and
against the limits below, and a problem is reported as one line naming the JSON path, e.g.
`accessors[2].count: 4294967296 is more than the 134217728 elements one accessor may hold`.

Limits (refused before anything is allocated):
- MAX_FILE_BYTES: a scene file, or one external buffer, 2 GiB;
- MAX_ACCESSOR_ELEMENTS: 2^27 elements per accessor (a mesh of 134 million vertices);
- every accessor must fit its bufferView, every bufferView its buffer, and every buffer must have
  the bytes it declares (files are measured with stat, data: URIs by their length).
"""

from __future__ import annotations

import math
from pathlib import Path

from viewer.errors import SceneError
from viewer.scene.uris import check_uri
from viewer.scene.animation import INTERPOLATIONS
from viewer.scene.gltf_json import COMPONENTS as TYPE_COMPONENTS, TEXTURE_SLOTS

MAX_FILE_BYTES = 2 << 30
MAX_ACCESSOR_ELEMENTS = 1 << 27
MAX_NODE_DEPTH = 2048  # levels of children; real skeletons and scenes stay far below (a rope of joints: hundreds)
MISSING = -1
COMPONENT_BYTES = {5120: 1, 5121: 1, 5122: 2, 5123: 2, 5125: 4, 5126: 4}
ALPHA_MODES = ("OPAQUE", "MASK", "BLEND")
TARGET_PATHS = ("translation", "rotation", "scale", "weights")
LIGHT_TYPES = ("point", "spot", "directional")
ARRAYS = ("scenes", "nodes", "meshes", "accessors", "bufferViews", "buffers", "images", "textures", "samplers",
          "materials", "animations", "skins", "cameras")


class Checker:
    def __init__(self, tree, path: Path, glb_bin: int | None):
        self.tree, self.path, self.glb_bin = tree, Path(path), glb_bin
        self.counts: dict[str, int] = {}

    def fail(self, where: str, message: str):
        raise SceneError(f"{where}: {message}", str(self.path))

    # ---- value checks -------------------------------------------------------------------
    def objects(self, key: str) -> list[dict]:
        value = self.tree.get(key, [])
        if not isinstance(value, list):
            self.fail(key, "must be a list")
        for i, v in enumerate(value):
            if not isinstance(v, dict):
                self.fail(f"{key}[{i}]", "must be an object")
        return value

    def obj(self, where: str, value, optional: bool = True) -> dict:
        if value is None and optional:
            return {}
        if not isinstance(value, dict):
            self.fail(where, "must be an object")
        return value

    def integer(self, where: str, value, lo: int = 0, hi: int | None = None) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(where, f"{_short(value)} is not an integer")
        if value < lo or (hi is not None and value > hi):
            self.fail(where, f"{value} is outside {lo}..{hi if hi is not None else 'inf'}")
        return value

    def index(self, where: str, value, into: str) -> int:
        n = self.counts[into] if into in self.counts else len(self.objects(into))
        if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < n:
            self.fail(where, f"{_short(value)} is not an index into {into} ({n} of them)")
        return value

    def number(self, where: str, value, lo: float = -math.inf, hi: float = math.inf) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            self.fail(where, f"{_short(value)} is not a finite number")
        if not lo <= value <= hi:
            self.fail(where, f"{value} is outside {lo}..{hi}")
        return float(value)

    def numbers(self, where: str, value, n: int, lo: float = -math.inf, hi: float = math.inf) -> None:
        if not isinstance(value, list) or len(value) != n:
            self.fail(where, f"must be a list of {n} numbers")
        for k, v in enumerate(value):
            self.number(f"{where}[{k}]", v, lo, hi)

    def choice(self, where: str, value, options) -> None:
        if value not in options:
            self.fail(where, f"{_short(value)} is not one of {', '.join(map(str, options))}")

    def string(self, where: str, value) -> str:
        if not isinstance(value, str):
            self.fail(where, f"{_short(value)} is not a string")
        return value

    def no_nulls(self) -> None:
        """glTF's schema allows null nowhere; readers would take a null for a present value."""
        stack = [("", self.tree)]
        while stack:
            where, value = stack.pop()
            if value is None:
                self.fail(where or "(root)", "is null")
            if isinstance(value, dict):
                stack.extend((f"{where}.{k}" if where else str(k), v) for k, v in value.items())
            elif isinstance(value, list):
                stack.extend((f"{where}[{i}]", v) for i, v in enumerate(value))

    # ---- the document -------------------------------------------------------------------
    def run(self) -> None:
        if not isinstance(self.tree, dict):
            self.fail("(root)", "must be an object")
        self.no_nulls()
        for key in ("extensions", "extras", "asset"):
            self.obj(key, self.tree.get(key))
        self.counts = {key: len(self.objects(key)) for key in ARRAYS}
        if "scene" in self.tree:
            self.index("scene", self.tree["scene"], "scenes")
        for i, s in enumerate(self.objects("scenes")):
            for k, n in enumerate(_list(self, f"scenes[{i}].nodes", s.get("nodes", []))):
                self.index(f"scenes[{i}].nodes[{k}]", n, "nodes")
        self.buffers()
        self.buffer_views()
        self.accessors()
        self.images_and_textures()
        self.materials()
        self.meshes()
        self.nodes()
        self.animations()
        self.lights()
        for i, s in enumerate(self.objects("skins")):
            for k, j in enumerate(_list(self, f"skins[{i}].joints", s.get("joints", []))):
                self.index(f"skins[{i}].joints[{k}]", j, "nodes")
        self.objects("cameras")
        self.objects("samplers")

    def buffers(self) -> None:
        self.sizes = []
        for i, b in enumerate(self.objects("buffers")):
            where = f"buffers[{i}]"
            length = self.integer(f"{where}.byteLength", b.get("byteLength"), 0, MAX_FILE_BYTES)
            uri = b.get("uri")
            if uri is None:
                have = self.glb_bin
                if have is None:
                    self.fail(where, "has no uri and the file has no BIN chunk")
            else:
                have = self.uri_bytes(f"{where}.uri", self.string(f"{where}.uri", uri))
                if have == MISSING:
                    self.fail(f"{where}.uri", f"'{uri[:60]}' does not exist in the scene's folder")
            if have is not None and length > have:
                self.fail(where, f"declares {length} bytes but has {have}")
            self.sizes.append(length)

    def uri_bytes(self, where: str, uri: str) -> int | None:
        """How many bytes a URI holds, without reading it (None: cannot say cheaply)."""
        check_uri(uri, self.path)
        if uri.startswith("data:"):
            head, _, data = uri.partition(",")
            if not _:
                self.fail(where, "is a data: URI without a comma")
            return len(data) * 3 // 4 if head.endswith(";base64") else len(data)
        from urllib.parse import unquote

        target = self.path.parent / unquote(uri)
        try:
            size = target.stat().st_size
        except OSError:
            return MISSING  # buffers fail; images get a placeholder (viewer/scene/placeholders.py)
        if size > MAX_FILE_BYTES:
            self.fail(where, f"'{uri[:60]}' is {size} bytes, more than the {MAX_FILE_BYTES} allowed")
        return size

    def buffer_views(self) -> None:
        for i, v in enumerate(self.objects("bufferViews")):
            where = f"bufferViews[{i}]"
            b = self.index(f"{where}.buffer", v.get("buffer"), "buffers")
            offset = self.integer(f"{where}.byteOffset", v.get("byteOffset", 0))
            length = self.integer(f"{where}.byteLength", v.get("byteLength"), 1)
            if "byteStride" in v:
                stride = self.integer(f"{where}.byteStride", v["byteStride"], 4, 252)
                if stride % 4:
                    self.fail(f"{where}.byteStride", f"{stride} is not a multiple of 4")
            if offset + length > self.sizes[b]:
                self.fail(where, f"bytes {offset}..{offset + length} lie outside buffer {b} ({self.sizes[b]} bytes)")

    def accessors(self) -> None:
        views = self.tree.get("bufferViews", [])
        for i, a in enumerate(self.objects("accessors")):
            where = f"accessors[{i}]"
            self.choice(f"{where}.componentType", a.get("componentType"), tuple(COMPONENT_BYTES))
            self.choice(f"{where}.type", a.get("type"), tuple(TYPE_COMPONENTS))
            count = self.integer(f"{where}.count", a.get("count"), 1)
            if count > MAX_ACCESSOR_ELEMENTS:
                self.fail(f"{where}.count", f"{count} is more than the {MAX_ACCESSOR_ELEMENTS} elements one accessor may hold")
            elem = COMPONENT_BYTES[a["componentType"]] * TYPE_COMPONENTS[a["type"]]
            offset = self.integer(f"{where}.byteOffset", a.get("byteOffset", 0))
            for key in ("min", "max"):
                if key in a:
                    self.numbers(f"{where}.{key}", a[key], TYPE_COMPONENTS[a["type"]])
            if "bufferView" in a:
                vi = self.index(f"{where}.bufferView", a["bufferView"], "bufferViews")
                v = views[vi]
                stride = v.get("byteStride") or elem
                need = offset + stride * (count - 1) + elem
                if need > v["byteLength"]:
                    self.fail(where, f"needs {need} bytes, bufferView {vi} has {v['byteLength']}")
            if "sparse" in a:
                self.sparse(f"{where}.sparse", self.obj(f"{where}.sparse", a["sparse"], False), count)

    def sparse(self, where: str, s: dict, count: int) -> None:
        self.integer(f"{where}.count", s.get("count"), 1, count)
        for part in ("indices", "values"):
            p = self.obj(f"{where}.{part}", s.get(part), False)
            self.index(f"{where}.{part}.bufferView", p.get("bufferView"), "bufferViews")
            self.integer(f"{where}.{part}.byteOffset", p.get("byteOffset", 0))
        self.choice(f"{where}.indices.componentType", s["indices"].get("componentType"), (5121, 5123, 5125))

    def images_and_textures(self) -> None:
        for i, im in enumerate(self.objects("images")):
            where = f"images[{i}]"
            if "uri" in im:
                self.uri_bytes(f"{where}.uri", self.string(f"{where}.uri", im["uri"]))
            elif "bufferView" in im:
                self.index(f"{where}.bufferView", im["bufferView"], "bufferViews")
            else:
                self.fail(where, "has neither a uri nor a bufferView")
        for i, t in enumerate(self.objects("textures")):
            if "source" in t:
                self.index(f"textures[{i}].source", t["source"], "images")
            if "sampler" in t:
                self.index(f"textures[{i}].sampler", t["sampler"], "samplers")

    def materials(self) -> None:
        for i, m in enumerate(self.objects("materials")):
            where = f"materials[{i}]"
            pbr = self.obj(f"{where}.pbrMetallicRoughness", m.get("pbrMetallicRoughness"))
            if "baseColorFactor" in pbr:
                self.numbers(f"{where}.pbrMetallicRoughness.baseColorFactor", pbr["baseColorFactor"], 4, 0.0, 1.0)
            for key in ("metallicFactor", "roughnessFactor"):
                if key in pbr:
                    self.number(f"{where}.pbrMetallicRoughness.{key}", pbr[key], 0.0, 1.0)
            if "emissiveFactor" in m:
                self.numbers(f"{where}.emissiveFactor", m["emissiveFactor"], 3, 0.0)
            if "alphaMode" in m:
                self.choice(f"{where}.alphaMode", m["alphaMode"], ALPHA_MODES)
            if "alphaCutoff" in m:
                self.number(f"{where}.alphaCutoff", m["alphaCutoff"], 0.0)
            if "doubleSided" in m and not isinstance(m["doubleSided"], bool):
                self.fail(f"{where}.doubleSided", "must be true or false")
            for group, slot in TEXTURE_SLOTS:
                holder = pbr if group else m
                if slot in holder:
                    info = self.obj(f"{where}.{slot}", holder[slot], False)
                    self.index(f"{where}.{slot}.index", info.get("index"), "textures")
                    if "texCoord" in info:
                        self.integer(f"{where}.{slot}.texCoord", info["texCoord"], 0, 7)
                    for key in ("scale", "strength"):
                        if key in info:
                            self.number(f"{where}.{slot}.{key}", info[key])
            ext = self.obj(f"{where}.extensions", m.get("extensions"))
            strength = self.obj(f"{where}.extensions.KHR_materials_emissive_strength", ext.get("KHR_materials_emissive_strength"))
            if "emissiveStrength" in strength:
                self.number(f"{where}.extensions.KHR_materials_emissive_strength.emissiveStrength", strength["emissiveStrength"], 0.0)

    def meshes(self) -> None:
        for i, m in enumerate(self.objects("meshes")):
            prims = _list(self, f"meshes[{i}].primitives", m.get("primitives"))
            if not prims:
                self.fail(f"meshes[{i}].primitives", "is empty")
            for k, p in enumerate(prims):
                where = f"meshes[{i}].primitives[{k}]"
                p = self.obj(where, p, False)
                attrs = self.obj(f"{where}.attributes", p.get("attributes"), False)
                if "POSITION" not in attrs:
                    self.fail(f"{where}.attributes", "has no POSITION")
                for name, acc in attrs.items():
                    self.index(f"{where}.attributes.{name}", acc, "accessors")
                if "indices" in p:
                    self.index(f"{where}.indices", p["indices"], "accessors")
                if "material" in p:
                    self.index(f"{where}.material", p["material"], "materials")
                if "mode" in p:
                    self.integer(f"{where}.mode", p["mode"], 0, 6)
                for t, target in enumerate(_list(self, f"{where}.targets", p.get("targets", []))):
                    for name, acc in self.obj(f"{where}.targets[{t}]", target, False).items():
                        self.index(f"{where}.targets[{t}].{name}", acc, "accessors")

    def nodes(self) -> None:
        nodes = self.objects("nodes")
        parent = [-1] * len(nodes)
        for i, n in enumerate(nodes):
            where = f"nodes[{i}]"
            for k, c in enumerate(_list(self, f"{where}.children", n.get("children", []))):
                c = self.index(f"{where}.children[{k}]", c, "nodes")
                if c == i or parent[c] != -1:
                    self.fail(f"{where}.children[{k}]", f"node {c} would have two parents or be its own child")
                parent[c] = i
            for key, kind in (("mesh", "meshes"), ("camera", "cameras"), ("skin", "skins")):
                if key in n:
                    self.index(f"{where}.{key}", n[key], kind)
            for key, size in (("matrix", 16), ("translation", 3), ("rotation", 4), ("scale", 3)):
                if key in n:
                    self.numbers(f"{where}.{key}", n[key], size)
            ext = self.obj(f"{where}.extensions", n.get("extensions"))
            ref = self.obj(f"{where}.extensions.KHR_lights_punctual", ext.get("KHR_lights_punctual"))
            if "light" in ref:
                lights = self._light_defs()
                if not (isinstance(ref["light"], int) and not isinstance(ref["light"], bool) and 0 <= ref["light"] < len(lights)):
                    self.fail(f"{where}.extensions.KHR_lights_punctual.light", f"{_short(ref['light'])} is not an index into the lights")
        self._depths(parent)

    def _depths(self, parent: list[int]) -> None:
        """Refuse cycles and hierarchies deeper than MAX_NODE_DEPTH, in time linear in the nodes:
        each node's depth is found once, walking up only to the nearest node already known."""
        depth = [-1] * len(parent)  # -1: not known yet; -2: on the path being walked
        for start in range(len(parent)):
            path, j = [], start
            while j != -1 and depth[j] == -1:
                depth[j] = -2
                path.append(j)
                j = parent[j]
            if j != -1 and depth[j] == -2:  # a cycle has no root: walking up met its own path
                self.fail(f"nodes[{j}]", "is part of a cycle of children")
            d = depth[j] if j != -1 else -1
            for k in reversed(path):
                d += 1
                depth[k] = d
            if path and d >= MAX_NODE_DEPTH:
                self.fail(f"nodes[{path[0]}]", f"is {d + 1} levels deep in the node hierarchy (at most {MAX_NODE_DEPTH})")

    def animations(self) -> None:
        for i, a in enumerate(self.objects("animations")):
            samplers = _list(self, f"animations[{i}].samplers", a.get("samplers", []))
            for k, s in enumerate(samplers):
                where = f"animations[{i}].samplers[{k}]"
                s = self.obj(where, s, False)
                self.index(f"{where}.input", s.get("input"), "accessors")
                self.index(f"{where}.output", s.get("output"), "accessors")
                if "interpolation" in s:
                    self.choice(f"{where}.interpolation", s["interpolation"], INTERPOLATIONS)
            for k, c in enumerate(_list(self, f"animations[{i}].channels", a.get("channels", []))):
                where = f"animations[{i}].channels[{k}]"
                c = self.obj(where, c, False)
                s = c.get("sampler")
                if isinstance(s, bool) or not isinstance(s, int) or not 0 <= s < len(samplers):
                    self.fail(f"{where}.sampler", f"{_short(s)} is not an index into this animation's samplers")
                target = self.obj(f"{where}.target", c.get("target"), False)
                if "node" in target:
                    self.index(f"{where}.target.node", target["node"], "nodes")
                self.choice(f"{where}.target.path", target.get("path"), TARGET_PATHS)

    def _light_defs(self) -> list:
        ext = self.obj("extensions", self.tree.get("extensions"))
        block = self.obj("extensions.KHR_lights_punctual", ext.get("KHR_lights_punctual"))
        return _list(self, "extensions.KHR_lights_punctual.lights", block.get("lights", []))

    def lights(self) -> None:
        for i, d in enumerate(self._light_defs()):
            where = f"extensions.KHR_lights_punctual.lights[{i}]"
            d = self.obj(where, d, False)
            self.choice(f"{where}.type", d.get("type"), LIGHT_TYPES)
            if "color" in d:
                self.numbers(f"{where}.color", d["color"], 3, 0.0)
            if "intensity" in d:
                self.number(f"{where}.intensity", d["intensity"], 0.0)
            if "range" in d:
                self.number(f"{where}.range", d["range"], 0.0)
            if d["type"] == "spot":
                spot = self.obj(f"{where}.spot", d.get("spot"))
                inner = self.number(f"{where}.spot.innerConeAngle", spot.get("innerConeAngle", 0.0), 0.0, math.pi / 2)
                outer = self.number(f"{where}.spot.outerConeAngle", spot.get("outerConeAngle", math.pi / 4), 0.0, math.pi / 2)
                if not inner < outer:
                    self.fail(f"{where}.spot", f"innerConeAngle {inner} is not below outerConeAngle {outer}")
            if "name" in d:
                self.string(f"{where}.name", d["name"])


def _list(checker: Checker, where: str, value) -> list:
    if not isinstance(value, list):
        checker.fail(where, "must be a list")
    return value


def _short(value) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def validate(tree, path: Path, glb_bin_bytes: int | None = None) -> None:
    """Raise SceneError naming the first problem; `glb_bin_bytes` is the BIN chunk's length."""
    Checker(tree, path, glb_bin_bytes).run()
