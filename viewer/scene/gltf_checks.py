"""What makes a glTF file unreadable, and what makes one of its objects unreadable.

A viewer draws what it can, as the Khronos Sample Viewer and three.js do. So there are two kinds
of problem, found at two times:

- **The document** (`check_document`, before anything else is read): a JSON tree that is not a
  glTF object, an `asset.version` of another major version, a top-level collection that is not a
  list, or a URI that leaves the scene's folder (`http:`, `file:`, `..`, an absolute path: the
  viewer reads nothing outside the folder, so such a file is refused rather than drawn in part).
  The container (GLB chunks, UTF-8, JSON syntax) and `extensionsRequired` are checked where they
  are read (viewer/scene/loader.py, viewer/scene/gltf_loader.py). These refuse the file.
- **One object** (`ObjectChecks`): an accessor whose bytes do not fit, a material factor of the
  wrong length, a light of an unknown type. Each object is checked the first time the loader uses
  it, and a problem raises `Broken` naming the object by its JSON pointer
  (`/accessors/2/count: 4294967296 is more than the 134217728 elements one accessor may hold`).
  The loader skips the smallest object that holds the problem (an attribute, a primitive, a
  texture, a light, an animation channel) with one warning, and draws the rest. Objects that
  nothing in the file's scene uses are never checked, and their bytes never read.

JSON `null` is no glTF value: a member whose value is null is treated as absent (one warning).
`extras` may hold anything and is never read.

Limits (an object beyond them is broken before anything is allocated for it):
- MAX_FILE_BYTES: a scene file, or one external buffer, 2 GiB;
- MAX_ACCESSOR_ELEMENTS: 2^27 elements per accessor (a mesh of 134 million vertices);
- MAX_ZEROS_BYTES: 1 GiB for an accessor without a bufferView, which has no bytes in the file;
- MAX_DERIVED_BYTES: 2 GiB for what is built from many accessors (morph deltas, instance matrices);
- MAX_NODE_DEPTH: levels of children below a root of the scene.
"""

from __future__ import annotations

import math

from viewer.errors import SceneError
from viewer.scene.uris import check_uri

MAX_FILE_BYTES = 2 << 30
MAX_ACCESSOR_ELEMENTS = 1 << 27
MAX_NODE_DEPTH = 2048  # real skeletons and scenes stay far below (a rope of joints: hundreds)
MAX_ZEROS_BYTES = 1 << 30  # an accessor without a bufferView (all zeros, or a sparse one's base), as float64
MAX_DERIVED_BYTES = 2 << 30  # arrays the loader builds from several accessors (morph deltas, instances)
COMPONENTS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
COMPONENT_BYTES = {5120: 1, 5121: 1, 5122: 2, 5123: 2, 5125: 4, 5126: 4}
ALPHA_MODES = ("OPAQUE", "MASK", "BLEND")
LIGHT_TYPES = ("point", "spot", "directional")
INTERPOLATIONS = ("LINEAR", "STEP", "CUBICSPLINE")
ARRAYS = ("scenes", "nodes", "meshes", "accessors", "bufferViews", "buffers", "images", "textures", "samplers",
          "materials", "animations", "skins", "cameras")
MESHOPT = ("EXT_meshopt_compression", "KHR_meshopt_compression")
MESHOPT_MODES = ("ATTRIBUTES", "TRIANGLES", "INDICES")
MESHOPT_FILTERS = ("NONE", "OCTAHEDRAL", "QUATERNION", "EXPONENTIAL", "COLOR")
# meshopt's codecs spend at least 2 bits on every 16 bytes of vertex data and more on indices, so
# no real stream decodes to more than 64 times its size; a declared 1024 is a bomb.
MESHOPT_MAX_RATIO = 1024


class Broken(Exception):
    """One object of the file cannot be read: where (a JSON pointer) and why."""

    def __init__(self, pointer: str, message: str):
        self.pointer, self.message = pointer, message
        super().__init__(f"{pointer}: {message}")


class Absent(Broken):
    """An object whose bytes the file does not carry, by its own description rather than by a
    fault: a buffer without `uri` in a .gltf (a validator cannot fault it either), a meshopt
    fallback buffer. What reads it is skipped like anything broken, but a file whose geometry is
    all absent is drawn empty rather than refused."""


def short(value) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


# ---- typed reads that name the JSON pointer of what is wrong -------------------------------------

def obj(where: str, value, optional: bool = True) -> dict:
    if value is None and optional:
        return {}
    if not isinstance(value, dict):
        raise Broken(where, "is not an object" if value is not None else "is missing")
    return value


def integer(where: str, value, lo: int = 0, hi: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise Broken(where, f"{short(value)} is not an integer" if value is not None else "is missing")
    if value < lo or (hi is not None and value > hi):
        raise Broken(where, f"{short(value)} is outside {lo}..{hi if hi is not None else 'inf'}")
    return value


def finite(value) -> float | None:
    """A JSON number as a finite float, or None (not a number, infinite, or an integer too large
    for a float: JSON's integers have no bound)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    try:
        f = float(value)
    except OverflowError:
        return None
    return f if math.isfinite(f) else None


def number(where: str, value, lo: float = -math.inf, hi: float = math.inf) -> float:
    f = finite(value)
    if f is None:
        raise Broken(where, f"{short(value)} is not a finite number" if value is not None else "is missing")
    if not lo <= f <= hi:
        raise Broken(where, f"{short(value)} is outside {lo}..{hi}")
    return f


def numbers(where: str, value, n: int, lo: float = -math.inf, hi: float = math.inf) -> list[float]:
    if not isinstance(value, list) or len(value) != n:
        raise Broken(where, f"is not a list of {n} numbers")
    return [number(f"{where}/{k}", v, lo, hi) for k, v in enumerate(value)]


def choice(where: str, value, options):
    if value not in options:
        raise Broken(where, f"{short(value)} is not one of {', '.join(map(str, options))}")
    return value


def string(where: str, value) -> str:
    if not isinstance(value, str):
        raise Broken(where, f"{short(value)} is not a string" if value is not None else "is missing")
    return value


def items(where: str, value) -> list:
    if not isinstance(value, list):
        raise Broken(where, "is not a list")
    return value


# ---- the document ---------------------------------------------------------------------------------

def check_document(tree, path, may_hold_nulls: bool = True) -> list[str]:
    """Refuse (SceneError) what makes the whole file unreadable; return the warnings of what was
    tidied (null members dropped). `tree` is edited in place. `may_hold_nulls=False` (the JSON
    text has no `null` in it) skips the walk that looks for them."""

    def fail(where: str, message: str):
        raise SceneError(f"{where}: {message}", str(path))

    if not isinstance(tree, dict):
        fail("(root)", "is not an object")
    warnings = []
    nulls = _drop_nulls(tree) if may_hold_nulls else []
    if nulls:
        warnings.append(f"{len(nulls)} null value{'s' if len(nulls) > 1 else ''} ignored, as if absent "
                        f"(first at {nulls[0]})")
    asset = tree.get("asset")
    if not isinstance(asset, dict):
        fail("/asset", "is missing or not an object: this is not glTF")
    version = asset.get("version")
    if not isinstance(version, str) or version.split(".")[0] != "2":
        fail("/asset/version", f"{short(version)} is not a glTF 2.x version")
    minimum = asset.get("minVersion")
    if isinstance(minimum, str) and minimum.split(".")[0] != "2":
        fail("/asset/minVersion", f"{short(minimum)}: the file needs a reader of another glTF version")
    for key in ARRAYS + ("extensionsUsed", "extensionsRequired"):
        if key in tree and not isinstance(tree[key], list):
            fail(f"/{key}", "is not a list")
    for k, name in enumerate(tree.get("extensionsRequired", [])):
        if not isinstance(name, str):
            fail(f"/extensionsRequired/{k}", f"{short(name)} is not an extension's name")
    used = tree.get("extensionsUsed", [])
    if not all(isinstance(name, str) for name in used):
        warnings.append(f"/extensionsUsed: {sum(not isinstance(n, str) for n in used)} entries that are not names ignored")
        tree["extensionsUsed"] = [name for name in used if isinstance(name, str)]
    for key in ("buffers", "images"):  # one rule for what may be opened: before anything is
        for i, item in enumerate(tree.get(key, [])):
            if isinstance(item, dict) and isinstance(item.get("uri"), str):
                check_uri(item["uri"], path)
    return warnings


def _drop_nulls(tree: dict) -> list[str]:
    """Remove every object member whose value is null (not `extras`, which is never read);
    the pointers of those removed."""
    removed, stack = [], [("", tree)]
    while stack:
        where, value = stack.pop()
        if isinstance(value, dict):
            for k in [k for k, v in value.items() if v is None]:
                del value[k]
                removed.append(f"{where}/{k}")
            stack.extend((f"{where}/{k}", v) for k, v in value.items() if k != "extras")
        elif isinstance(value, list):
            stack.extend((f"{where}/{i}", v) for i, v in enumerate(value))
    return sorted(removed)


# ---- one object at a time --------------------------------------------------------------------------

class ObjectChecks:
    """Each object's checks, run the first time it is asked for and remembered (a broken object
    raises the same Broken every time). `doc` is the viewer.scene.gltf_json.GltfDocument."""

    def __init__(self, doc):
        self.doc, self.tree = doc, doc.tree
        self._done: dict[tuple, Broken | None] = {}

    def _once(self, key: tuple, check) -> None:
        if key not in self._done:
            try:
                check()
                self._done[key] = None
            except Broken as exc:
                self._done[key] = exc
        if self._done[key] is not None:
            raise self._done[key]

    def item(self, key: str, index) -> dict:
        """tree[key][index] as an object, or Broken naming the index."""
        values = self.tree.get(key, [])
        if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < len(values):
            raise Broken(f"/{key}/{short(index)}", f"does not exist ({len(values)} {key})")
        return obj(f"/{key}/{index}", values[index], optional=False)

    def index(self, where: str, value, into: str) -> int:
        n = len(self.tree.get(into, []))
        if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < n:
            raise Broken(where, f"{short(value)} is not an index into {into} ({n} of them)")
        return value

    # ---- buffers, views, accessors ------------------------------------------------------------
    def buffer(self, i: int) -> dict:
        b = self.item("buffers", i)
        self._once(("buffer", i), lambda: self._buffer(i, b))
        return b

    def _buffer(self, i: int, b: dict) -> None:
        integer(f"/buffers/{i}/byteLength", b.get("byteLength"), 1, MAX_FILE_BYTES)
        obj(f"/buffers/{i}/extensions", b.get("extensions"))
        if "uri" in b:
            string(f"/buffers/{i}/uri", b["uri"])

    def buffer_view(self, i: int) -> dict:
        v = self.item("bufferViews", i)
        self._once(("view", i), lambda: self._buffer_view(i, v))
        return v

    def _buffer_view(self, i: int, v: dict) -> None:
        where = f"/bufferViews/{i}"
        self.index(f"{where}/buffer", v.get("buffer"), "buffers")
        integer(f"{where}/byteOffset", v.get("byteOffset", 0))
        integer(f"{where}/byteLength", v.get("byteLength"), 1, MAX_FILE_BYTES)
        if "byteStride" in v:
            stride = integer(f"{where}/byteStride", v["byteStride"], 4, 252)
            if stride % 4:
                raise Broken(f"{where}/byteStride", f"{stride} is not a multiple of 4")
        ext = obj(f"{where}/extensions", v.get("extensions"))
        for name in MESHOPT:
            if name in ext:
                self._meshopt(f"{where}/extensions/{name}", obj(f"{where}/extensions/{name}", ext[name], False), v)
                break

    def _meshopt(self, where: str, m: dict, view: dict) -> None:
        self.index(f"{where}/buffer", m.get("buffer"), "buffers")
        integer(f"{where}/byteOffset", m.get("byteOffset", 0))
        integer(f"{where}/byteLength", m.get("byteLength"), 1, MAX_FILE_BYTES)
        stride = integer(f"{where}/byteStride", m.get("byteStride"), 1, 256)
        count = integer(f"{where}/count", m.get("count"), 1, MAX_ACCESSOR_ELEMENTS)
        mode = choice(f"{where}/mode", m.get("mode"), MESHOPT_MODES)
        choice(f"{where}/filter", m.get("filter", "NONE"), MESHOPT_FILTERS)
        if mode == "ATTRIBUTES" and stride % 4:
            raise Broken(f"{where}/byteStride", f"{stride} is not a multiple of 4, as ATTRIBUTES need")
        if mode != "ATTRIBUTES" and stride not in (2, 4):
            raise Broken(f"{where}/byteStride", f"{stride}: {mode} are 2 or 4 bytes each")
        size = count * stride
        if not view["byteLength"] <= size <= view["byteLength"] + 3:  # the view is the decoded data (padding aside)
            raise Broken(where, f"decodes to {size} bytes, its bufferView says {view['byteLength']}")
        if size > MESHOPT_MAX_RATIO * m["byteLength"] + 65536:  # a decompression bomb: declared, never encoded
            raise Broken(where, f"would decode {m['byteLength']} bytes to {size}, beyond what meshopt's codecs reach")

    def accessor(self, i: int) -> dict:
        a = self.item("accessors", i)
        self._once(("accessor", i), lambda: self._accessor(i, a))
        return a

    def _accessor(self, i: int, a: dict) -> None:
        where = f"/accessors/{i}"
        ctype = choice(f"{where}/componentType", a.get("componentType"), tuple(COMPONENT_BYTES))
        kind = choice(f"{where}/type", a.get("type"), tuple(COMPONENTS))
        count = integer(f"{where}/count", a.get("count"), 1)
        if count > MAX_ACCESSOR_ELEMENTS:
            raise Broken(f"{where}/count", f"{count} is more than the {MAX_ACCESSOR_ELEMENTS} elements one accessor may hold")
        offset = integer(f"{where}/byteOffset", a.get("byteOffset", 0))
        if "normalized" in a and not isinstance(a["normalized"], bool):
            raise Broken(f"{where}/normalized", "is not true or false")
        elem = COMPONENT_BYTES[ctype] * COMPONENTS[kind]
        if "bufferView" not in a and count * COMPONENTS[kind] * 8 > MAX_ZEROS_BYTES:
            # no bytes behind it: what it costs is only what it declares (zeros, as float64)
            raise Broken(f"{where}/count", f"{count} {kind} without a bufferView would be "
                         f"{count * COMPONENTS[kind] * 8 >> 20} MiB of zeros, more than {MAX_ZEROS_BYTES >> 20} MiB")
        if "bufferView" in a:
            vi = self.index(f"{where}/bufferView", a["bufferView"], "bufferViews")
            v = self.buffer_view(vi)
            stride = v.get("byteStride") or elem
            need = offset + stride * (count - 1) + elem
            if need > v["byteLength"]:
                raise Broken(where, f"needs {need} bytes, bufferView {vi} has {v['byteLength']}")
        if "sparse" in a:
            s = obj(f"{where}/sparse", a["sparse"], False)
            n = integer(f"{where}/sparse/count", s.get("count"), 1, count)
            ind = obj(f"{where}/sparse/indices", s.get("indices"), False)
            val = obj(f"{where}/sparse/values", s.get("values"), False)
            itype = choice(f"{where}/sparse/indices/componentType", ind.get("componentType"), (5121, 5123, 5125))
            for part, p, size in (("indices", ind, COMPONENT_BYTES[itype]), ("values", val, elem)):
                vi = self.index(f"{where}/sparse/{part}/bufferView", p.get("bufferView"), "bufferViews")
                off = integer(f"{where}/sparse/{part}/byteOffset", p.get("byteOffset", 0))
                v = self.buffer_view(vi)
                if off + n * size > v["byteLength"]:
                    raise Broken(f"{where}/sparse/{part}", f"needs {off + n * size} bytes, bufferView {vi} has {v['byteLength']}")

    # ---- images, textures, samplers, materials ------------------------------------------------
    def image(self, i: int) -> dict:
        im = self.item("images", i)
        self._once(("image", i), lambda: self._image(i, im))
        return im

    def _image(self, i: int, im: dict) -> None:
        if "uri" in im:
            string(f"/images/{i}/uri", im["uri"])
        elif "bufferView" in im:
            self.buffer_view(self.index(f"/images/{i}/bufferView", im["bufferView"], "bufferViews"))
        else:
            raise Broken(f"/images/{i}", "has neither a uri nor a bufferView")

    def texture(self, i: int) -> dict:
        t = self.item("textures", i)
        self._once(("texture", i), lambda: self._texture(i, t))
        return t

    def _texture(self, i: int, t: dict) -> None:
        if "sampler" in t:
            self.index(f"/textures/{i}/sampler", t["sampler"], "samplers")
        # Its image sources (`source`, an extension's) are checked one by one as they are tried:
        # a broken one leaves the others.
        obj(f"/textures/{i}/extensions", t.get("extensions"))

    def sampler(self, i: int) -> dict:
        s = self.item("samplers", i)
        self._once(("sampler", i), lambda: self._sampler(i, s))
        return s

    def _sampler(self, i: int, s: dict) -> None:
        from viewer.scene.model import MAG_FILTERS, MIN_FILTERS, WRAP_MODES

        for key, allowed in (("wrapS", WRAP_MODES), ("wrapT", WRAP_MODES), ("minFilter", MIN_FILTERS),
                             ("magFilter", MAG_FILTERS)):
            if key in s:
                choice(f"/samplers/{i}/{key}", s[key], allowed)

    def texture_info(self, where: str, info) -> dict:
        """A material's reference to a texture (index, texCoord, scale or strength, transform)."""
        info = obj(where, info, False)
        self.index(f"{where}/index", info.get("index"), "textures")
        if "texCoord" in info:
            integer(f"{where}/texCoord", info["texCoord"], 0, 7)
        for key in ("scale", "strength"):
            if key in info:
                number(f"{where}/{key}", info[key])
        ext = obj(f"{where}/extensions", info.get("extensions"))
        if "KHR_texture_transform" in ext:
            tt = obj(f"{where}/extensions/KHR_texture_transform", ext["KHR_texture_transform"], False)
            for key, n in (("offset", 2), ("scale", 2)):
                if key in tt:
                    numbers(f"{where}/extensions/KHR_texture_transform/{key}", tt[key], n)
            if "rotation" in tt:
                number(f"{where}/extensions/KHR_texture_transform/rotation", tt["rotation"])
            if "texCoord" in tt:
                integer(f"{where}/extensions/KHR_texture_transform/texCoord", tt["texCoord"], 0, 7)
        return info

    def material(self, i: int) -> dict:
        m = self.item("materials", i)
        self._once(("material", i), lambda: self._material(i, m))
        return m

    def _material(self, i: int, m: dict) -> None:
        where = f"/materials/{i}"
        pbr = obj(f"{where}/pbrMetallicRoughness", m.get("pbrMetallicRoughness"))
        if "baseColorFactor" in pbr:
            numbers(f"{where}/pbrMetallicRoughness/baseColorFactor", pbr["baseColorFactor"], 4, 0.0, 1.0)
        for key in ("metallicFactor", "roughnessFactor"):
            if key in pbr:
                number(f"{where}/pbrMetallicRoughness/{key}", pbr[key], 0.0, 1.0)
        if "emissiveFactor" in m:
            numbers(f"{where}/emissiveFactor", m["emissiveFactor"], 3, 0.0)
        if "alphaMode" in m:
            choice(f"{where}/alphaMode", m["alphaMode"], ALPHA_MODES)
        if "alphaCutoff" in m:
            number(f"{where}/alphaCutoff", m["alphaCutoff"], 0.0)
        if "doubleSided" in m and not isinstance(m["doubleSided"], bool):
            raise Broken(f"{where}/doubleSided", "is not true or false")
        ext = obj(f"{where}/extensions", m.get("extensions"))
        strength = obj(f"{where}/extensions/KHR_materials_emissive_strength", ext.get("KHR_materials_emissive_strength"))
        if "emissiveStrength" in strength:
            number(f"{where}/extensions/KHR_materials_emissive_strength/emissiveStrength", strength["emissiveStrength"], 0.0)

    # ---- meshes, nodes, skins ------------------------------------------------------------------
    def mesh(self, i: int) -> dict:
        m = self.item("meshes", i)
        self._once(("mesh", i), lambda: self._mesh(i, m))
        return m

    def _mesh(self, i: int, m: dict) -> None:
        prims = items(f"/meshes/{i}/primitives", m.get("primitives"))
        if not prims:
            raise Broken(f"/meshes/{i}/primitives", "is empty")

    def primitive(self, mi: int, pi: int) -> dict:
        p = obj(f"/meshes/{mi}/primitives/{pi}", self.mesh(mi)["primitives"][pi], False)
        self._once(("primitive", mi, pi), lambda: self._primitive(mi, pi, p))
        return p

    def _primitive(self, mi: int, pi: int, p: dict) -> None:
        # Attributes, indices and morph targets are checked as they are read: a broken optional
        # attribute drops only itself.
        where = f"/meshes/{mi}/primitives/{pi}"
        obj(f"{where}/attributes", p.get("attributes"), False)
        obj(f"{where}/extensions", p.get("extensions"))
        if "indices" in p:
            self.index(f"{where}/indices", p["indices"], "accessors")
        if "mode" in p:
            integer(f"{where}/mode", p["mode"], 0, 6)

    def node(self, i: int) -> dict:
        n = self.item("nodes", i)
        self._once(("node", i), lambda: self._node(i, n))
        return n

    def _node(self, i: int, n: dict) -> None:
        where = f"/nodes/{i}"
        items(f"{where}/children", n.get("children", []))
        obj(f"{where}/extensions", n.get("extensions"))
        for key, size in (("matrix", 16), ("translation", 3), ("rotation", 4), ("scale", 3)):
            if key in n:
                numbers(f"{where}/{key}", n[key], size)

    def node_reference(self, i: int, key: str, into: str) -> int | None:
        """A node's mesh, camera or skin: its index, or None where it has none."""
        n = self.node(i)
        return self.index(f"/nodes/{i}/{key}", n[key], into) if key in n else None

    def skin(self, i: int) -> dict:
        s = self.item("skins", i)
        self._once(("skin", i), lambda: self._skin(i, s))
        return s

    def _skin(self, i: int, s: dict) -> None:
        joints = items(f"/skins/{i}/joints", s.get("joints"))
        if not joints:
            raise Broken(f"/skins/{i}/joints", "is empty")
        for k, j in enumerate(joints):
            self.index(f"/skins/{i}/joints/{k}", j, "nodes")
        if "inverseBindMatrices" in s:
            self.index(f"/skins/{i}/inverseBindMatrices", s["inverseBindMatrices"], "accessors")

    # ---- lights and animations -----------------------------------------------------------------
    def light(self, i: int) -> dict:
        where = f"/extensions/KHR_lights_punctual/lights/{i}"
        root = obj("/extensions", self.tree.get("extensions"))
        block = obj("/extensions/KHR_lights_punctual", root.get("KHR_lights_punctual"))
        defs = items("/extensions/KHR_lights_punctual/lights", block.get("lights", []))
        if isinstance(i, bool) or not isinstance(i, int) or not 0 <= i < len(defs):
            raise Broken(f"/extensions/KHR_lights_punctual/lights/{short(i)}", f"does not exist ({len(defs)} lights)")
        d = obj(where, defs[i], False)
        self._once(("light", i), lambda: self._light(where, d))
        return d

    def _light(self, where: str, d: dict) -> None:
        kind = choice(f"{where}/type", d.get("type"), LIGHT_TYPES)
        if "color" in d:
            numbers(f"{where}/color", d["color"], 3, 0.0)
        if "intensity" in d:
            number(f"{where}/intensity", d["intensity"], 0.0)
        if "range" in d:
            number(f"{where}/range", d["range"], 0.0)
        if kind == "spot":
            spot = obj(f"{where}/spot", d.get("spot"))
            inner = number(f"{where}/spot/innerConeAngle", spot.get("innerConeAngle", 0.0), 0.0, math.pi / 2)
            outer = number(f"{where}/spot/outerConeAngle", spot.get("outerConeAngle", math.pi / 4), 0.0, math.pi / 2)
            if not inner < outer:
                raise Broken(f"{where}/spot", f"innerConeAngle {inner} is not below outerConeAngle {outer}")

    def animation_sampler(self, a: int, s: int) -> dict:
        anim = self.item("animations", a)
        samplers = items(f"/animations/{a}/samplers", anim.get("samplers", []))
        if isinstance(s, bool) or not isinstance(s, int) or not 0 <= s < len(samplers):
            raise Broken(f"/animations/{a}/samplers/{short(s)}", f"does not exist ({len(samplers)} samplers)")
        where = f"/animations/{a}/samplers/{s}"
        sampler = obj(where, samplers[s], False)

        def check():
            self.accessor(self.index(f"{where}/input", sampler.get("input"), "accessors"))
            self.accessor(self.index(f"{where}/output", sampler.get("output"), "accessors"))
            if "interpolation" in sampler:
                choice(f"{where}/interpolation", sampler["interpolation"], INTERPOLATIONS)

        self._once(("animation sampler", a, s), check)
        return sampler
