"""A glTF file's materials and their textures, read the first time a drawn primitive uses one.

Every texture slot, the core five and those of the material extensions, is read the same way: its
textureInfo checked (index, texCoord, KHR_texture_transform), its texture's image sources tried
in order (KTX2, WebP, AVIF, then the core `source`), a placeholder where none decodes. A broken
slot is skipped with one warning and the material drawn without it; a broken material is the
default material; a broken extension leaves the material without that feature.
"""

from __future__ import annotations

import time

import numpy as np

from viewer.scene.gltf_checks import Broken, number, numbers, obj
from viewer.scene.gltf_json import GltfDocument
from viewer.scene.image_codecs import ImageProblem, decode_image, image_format
from viewer.scene.material_features import (FEATURE_SLOTS, Anisotropy, Clearcoat, Iridescence, Sheen, Specular,
                                            SpecularGlossiness, Transmission, Volume, DiffuseTransmission)
from viewer.scene.model import Material, Sampler, Scene, Texture
from viewer.scene.placeholders import PLACEHOLDERS
from viewer.scene.texture_transform import uv_matrix

IMAGE_SOURCES = ("KHR_texture_basisu", "EXT_texture_webp", "EXT_texture_avif")
SLOTS = ((("pbrMetallicRoughness", "baseColorTexture"), "base_color"),
         (("pbrMetallicRoughness", "metallicRoughnessTexture"), "metallic_roughness"),
         ((None, "normalTexture"), "normal"), ((None, "occlusionTexture"), "occlusion"),
         ((None, "emissiveTexture"), "emissive"))
PLACEHOLDER_SLOT = {"base_color": "baseColor", "metallic_roughness": "metallicRoughness", "normal": "normal",
                    "occlusion": "occlusion", "emissive": "emissive", "clearcoat_normal": "normal",
                    "anisotropy": "anisotropy"}  # the other feature slots: white, the factor alone

class Images:
    """Decoded images by index; a missing or unreadable one is None (the caller falls back)."""

    def __init__(self, doc: GltfDocument, warnings: list[str]):
        self.doc, self.warnings = doc, warnings
        self._pixels: dict[int, np.ndarray | ImageProblem] = {}

    def pixels(self, index: int) -> np.ndarray:
        """The image's pixels, or ImageProblem (raised) saying why there are none."""
        if index not in self._pixels:
            try:
                data = self.doc.image_bytes(index)
                t0 = time.perf_counter()
                try:
                    self._pixels[index] = decode_image(data)
                finally:
                    self.doc.timed(image_format(data), time.perf_counter() - t0)
            except Broken as exc:
                self._pixels[index] = ImageProblem(f"cannot be read ({exc})")
            except ImageProblem as exc:
                self._pixels[index] = exc
        found = self._pixels[index]
        if isinstance(found, ImageProblem):
            raise found
        return found

    def label(self, index: int) -> str:
        im = self.doc.list("images")[index] if 0 <= index < len(self.doc.list("images")) else {}
        label = im.get("uri", f"bufferView {im.get('bufferView')}") if isinstance(im, dict) else "?"
        return f"image {index} ('{str(label)[:40]}')"


def _sampler(doc: GltfDocument, index: int | None, warnings: list[str]) -> Sampler:
    if index is None:
        return Sampler()
    try:
        s = doc.checks.sampler(index)
    except Broken as exc:
        warnings.append(f"{exc}: the default sampler is used")
        return Sampler()
    values = {}
    for key, field_name in (("wrapS", "wrap_s"), ("wrapT", "wrap_t"), ("minFilter", "min_filter"),
                            ("magFilter", "mag_filter")):
        if key in s:
            values[field_name] = int(s[key])
    return Sampler(**values)


def _uv_transform(info: dict) -> tuple[int, tuple | None]:
    """(UV set, (offset, rotation, scale) of its KHR_texture_transform or None) of a checked textureInfo."""
    uv_set = int(info.get("texCoord", 0))
    ext = (info.get("extensions") or {}).get("KHR_texture_transform")
    if ext is None:
        return uv_set, None
    if "texCoord" in ext:
        uv_set = int(ext["texCoord"])
    parts = (tuple(float(v) for v in ext.get("offset", (0.0, 0.0))), float(ext.get("rotation", 0.0)),
             tuple(float(v) for v in ext.get("scale", (1.0, 1.0))))
    return uv_set, parts


class Materials:
    """The file's materials, read the first time a drawn primitive uses one, with their textures."""

    def __init__(self, doc: GltfDocument, scene: Scene, warnings: list[str]):
        self.doc, self.scene, self.warnings = doc, scene, warnings
        self.images = Images(doc, warnings)
        self.textures: dict[tuple[int, str], Texture | None] = {}
        self.index: dict[int | None, int] = {}  # file material (None: the default) -> scene.materials

    def scene_index(self, file_index, where: str) -> int:
        if file_index is not None:
            try:
                self.doc.checks.index(f"{where}/material", file_index, "materials")
            except Broken as exc:
                self.warnings.append(f"{exc}: the default material is drawn")
                file_index = None
        if file_index not in self.index:
            if file_index is None:
                mat = default_material()
            else:
                try:
                    mat = self._material(file_index)
                except Broken as exc:
                    self.warnings.append(f"/materials/{file_index} skipped: {exc}: the default material is drawn")
                    mat = default_material()
            self.scene.materials.append(mat)
            self.index[file_index] = len(self.scene.materials) - 1
        return self.index[file_index]

    def _material(self, index: int) -> Material:
        m = self.doc.checks.material(index)
        pbr = m.get("pbrMetallicRoughness", {})
        ext = m.get("extensions", {})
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
            holder = pbr if group else m
            if key in holder:
                self._slot(mat, f"/materials/{index}{'/' + group if group else ''}/{key}", holder[key], slot)
        self._features(index, m, mat)
        return mat

    def _slot(self, mat: Material, where: str, value, slot: str) -> dict | None:
        """Read one texture slot (core or a feature's) into `mat`: its texture, UV set and transform.
        A broken slot is skipped with a warning (None); else its checked textureInfo."""
        try:
            info = self.doc.checks.texture_info(where, value)
            uv_set, parts = _uv_transform(info)
            if uv_set not in (0, 1):
                raise Broken(f"{where}/texCoord", f"{uv_set}: only TEXCOORD_0 and TEXCOORD_1 are read")
            texture = self.texture(info["index"], slot)
        except Broken as exc:
            self.warnings.append(f"{where} skipped: {exc}")
            return None
        if slot in FEATURE_SLOTS:
            mat.feature_textures[slot] = texture
        else:
            setattr(mat, f"{slot}_texture", texture)
        if uv_set:
            mat.uv_sets[slot] = uv_set
        if parts is not None:
            mat.uv_transform_parts[slot] = parts
            mat.uv_transforms[slot] = uv_matrix(*parts)
        if slot == "normal":
            mat.normal_scale = float(info.get("scale", 1.0))
        if slot == "occlusion":
            mat.occlusion_strength = float(info.get("strength", 1.0))
        return info

    # ---- the material extensions (viewer/scene/material_features.py) --------------------------
    def _features(self, index: int, m: dict, mat: Material) -> None:
        ext = m.get("extensions", {})
        readers = (("KHR_materials_pbrSpecularGlossiness", self._spec_gloss), ("KHR_materials_clearcoat", self._clearcoat),
                   ("KHR_materials_sheen", self._sheen), ("KHR_materials_iridescence", self._iridescence),
                   ("KHR_materials_anisotropy", self._anisotropy), ("KHR_materials_transmission", self._transmission),
                   ("KHR_materials_volume", self._volume), ("KHR_materials_diffuse_transmission", self._diffuse_transmission))
        for name, read in readers:
            if name in ext:
                where = f"/materials/{index}/extensions/{name}"
                try:
                    read(mat, obj(where, ext[name], False), where)
                except Broken as exc:
                    self.warnings.append(f"{where} skipped (drawn without it): {exc}")
        if "KHR_materials_specular" in ext or "KHR_materials_ior" in ext:
            where = f"/materials/{index}/extensions"
            try:
                self._specular(mat, obj(f"{where}/KHR_materials_specular", ext.get("KHR_materials_specular")),
                               obj(f"{where}/KHR_materials_ior", ext.get("KHR_materials_ior")), where)
            except Broken as exc:
                self.warnings.append(f"{where}/KHR_materials_specular and KHR_materials_ior skipped (drawn without "
                                     f"them): {exc}")
        if "KHR_materials_unlit" in ext:
            mat.unlit = True
        if "KHR_materials_dispersion" in ext and mat.volume is not None:  # it applies to a volume only
            where = f"/materials/{index}/extensions/KHR_materials_dispersion"
            try:
                mat.volume.dispersion = number(f"{where}/dispersion", obj(where, ext["KHR_materials_dispersion"], False)
                                               .get("dispersion", 0.0), 0.0)
            except Broken as exc:
                self.warnings.append(f"{where} skipped (drawn without it): {exc}")

    def _texture_of(self, mat: Material, e: dict, where: str, key: str, slot: str) -> None:
        if key in e:
            self._slot(mat, f"{where}/{key}", e[key], slot)

    def _clearcoat(self, mat: Material, e: dict, where: str) -> None:
        mat.clearcoat = Clearcoat(factor=number(f"{where}/clearcoatFactor", e.get("clearcoatFactor", 0.0), 0.0, 1.0),
                                  roughness=number(f"{where}/clearcoatRoughnessFactor", e.get("clearcoatRoughnessFactor", 0.0),
                                                   0.0, 1.0))
        self._texture_of(mat, e, where, "clearcoatTexture", "clearcoat")
        self._texture_of(mat, e, where, "clearcoatRoughnessTexture", "clearcoat_roughness")
        info = self._slot(mat, f"{where}/clearcoatNormalTexture", e["clearcoatNormalTexture"], "clearcoat_normal") \
            if "clearcoatNormalTexture" in e else None
        if info is not None:
            mat.clearcoat.normal_scale = float(info.get("scale", 1.0))

    def _sheen(self, mat: Material, e: dict, where: str) -> None:
        mat.sheen = Sheen(color=tuple(numbers(f"{where}/sheenColorFactor", e.get("sheenColorFactor", [0.0, 0.0, 0.0]), 3, 0.0, 1.0)),
                          roughness=number(f"{where}/sheenRoughnessFactor", e.get("sheenRoughnessFactor", 0.0), 0.0, 1.0))
        self._texture_of(mat, e, where, "sheenColorTexture", "sheen_color")
        self._texture_of(mat, e, where, "sheenRoughnessTexture", "sheen_roughness")

    def _specular(self, mat: Material, spec: dict, ior: dict, where: str) -> None:
        s = f"{where}/KHR_materials_specular"
        value = number(f"{where}/KHR_materials_ior/ior", ior.get("ior", 1.5), 0.0)
        if 0.0 < value < 1.0:  # the extension allows 0 (an F0 of 1) and 1 and above
            raise Broken(f"{where}/KHR_materials_ior/ior", f"{value} is between 0 and 1")
        mat.specular = Specular(factor=number(f"{s}/specularFactor", spec.get("specularFactor", 1.0), 0.0, 1.0),
                                color=tuple(numbers(f"{s}/specularColorFactor", spec.get("specularColorFactor", [1.0, 1.0, 1.0]),
                                                    3, 0.0)),
                                ior=value)
        self._texture_of(mat, spec, s, "specularTexture", "specular")
        self._texture_of(mat, spec, s, "specularColorTexture", "specular_color")

    def _iridescence(self, mat: Material, e: dict, where: str) -> None:
        lo = number(f"{where}/iridescenceThicknessMinimum", e.get("iridescenceThicknessMinimum", 100.0), 0.0)
        hi = number(f"{where}/iridescenceThicknessMaximum", e.get("iridescenceThicknessMaximum", 400.0), 0.0)
        mat.iridescence = Iridescence(factor=number(f"{where}/iridescenceFactor", e.get("iridescenceFactor", 0.0), 0.0, 1.0),
                                      ior=number(f"{where}/iridescenceIor", e.get("iridescenceIor", 1.3), 1.0),
                                      thickness_min=lo, thickness_max=hi)
        self._texture_of(mat, e, where, "iridescenceTexture", "iridescence")
        self._texture_of(mat, e, where, "iridescenceThicknessTexture", "iridescence_thickness")

    def _anisotropy(self, mat: Material, e: dict, where: str) -> None:
        mat.anisotropy = Anisotropy(strength=number(f"{where}/anisotropyStrength", e.get("anisotropyStrength", 0.0), 0.0, 1.0),
                                    rotation=number(f"{where}/anisotropyRotation", e.get("anisotropyRotation", 0.0)))
        self._texture_of(mat, e, where, "anisotropyTexture", "anisotropy")

    def _transmission(self, mat: Material, e: dict, where: str) -> None:
        mat.transmission = Transmission(factor=number(f"{where}/transmissionFactor", e.get("transmissionFactor", 0.0), 0.0, 1.0))
        self._texture_of(mat, e, where, "transmissionTexture", "transmission")

    def _diffuse_transmission(self, mat: Material, e: dict, where: str) -> None:
        mat.diffuse_transmission = DiffuseTransmission(
            factor=number(f"{where}/diffuseTransmissionFactor", e.get("diffuseTransmissionFactor", 0.0), 0.0, 1.0),
            color=tuple(numbers(f"{where}/diffuseTransmissionColorFactor", e.get("diffuseTransmissionColorFactor", [1.0, 1.0, 1.0]),
                                3, 0.0, 1.0)))
        self._texture_of(mat, e, where, "diffuseTransmissionTexture", "diffuse_transmission")
        self._texture_of(mat, e, where, "diffuseTransmissionColorTexture", "diffuse_transmission_color")

    def _volume(self, mat: Material, e: dict, where: str) -> None:
        """A bad thickness refuses the volume (thin-walled); a bad attenuation distance (the
        extension wants it positive) is repaired to none, with a warning."""
        volume = Volume(thickness=number(f"{where}/thicknessFactor", e.get("thicknessFactor", 0.0), 0.0),
                        attenuation_color=tuple(numbers(f"{where}/attenuationColor", e.get("attenuationColor", [1.0, 1.0, 1.0]),
                                                        3, 0.0, 1.0)))
        if "attenuationDistance" in e:
            try:
                distance = number(f"{where}/attenuationDistance", e["attenuationDistance"], 0.0)
                if distance <= 0.0:
                    raise Broken(f"{where}/attenuationDistance", f"{distance} is not positive")
                volume.attenuation_distance = distance
            except Broken as exc:
                self.warnings.append(f"{exc}: drawn without attenuation")
        mat.volume = volume
        self._texture_of(mat, e, where, "thicknessTexture", "thickness")

    def _spec_gloss(self, mat: Material, e: dict, where: str) -> None:
        """The specular-glossiness workflow: its diffuse takes the base colour's place (factor and
        texture), metallic-roughness is left out; specular and glossiness are their own."""
        sg = SpecularGlossiness(diffuse=tuple(numbers(f"{where}/diffuseFactor", e.get("diffuseFactor", [1.0, 1.0, 1.0, 1.0]),
                                                      4, 0.0, 1.0)),
                                specular=tuple(numbers(f"{where}/specularFactor", e.get("specularFactor", [1.0, 1.0, 1.0]),
                                                       3, 0.0, 1.0)),
                                glossiness=number(f"{where}/glossinessFactor", e.get("glossinessFactor", 1.0), 0.0, 1.0))
        mat.spec_gloss = sg
        mat.base_color, mat.metallic, mat.roughness = sg.diffuse, 0.0, 1.0 - sg.glossiness
        mat.base_color_texture = mat.metallic_roughness_texture = None
        mat.uv_sets.pop("base_color", None), mat.uv_transforms.pop("base_color", None)
        mat.uv_transform_parts.pop("base_color", None)
        self._texture_of(mat, e, where, "diffuseTexture", "base_color")
        self._texture_of(mat, e, where, "specularGlossinessTexture", "specular_glossiness")

    def texture(self, index: int, slot: str) -> Texture:
        """textures[index] for a slot: the first of its image sources that decodes; where none
        does, the slot's placeholder (a visible checker for base colour), with one warning."""
        key = (index, slot)
        if key not in self.textures:
            t = self.doc.checks.texture(index)
            ext = t.get("extensions") or {}
            sources = [(f"/textures/{index}/extensions/{name}/source", ext[name]["source"]) for name in IMAGE_SOURCES
                       if isinstance(ext.get(name), dict) and "source" in ext[name]]
            if "source" in t:
                sources.append((f"/textures/{index}/source", t["source"]))
            pixels, problems = None, []
            for where, source in sources:
                try:
                    self.doc.checks.index(where, source, "images")
                except Broken as exc:
                    problems.append(str(exc))
                    continue
                try:
                    pixels = self.images.pixels(source)
                    break
                except ImageProblem as exc:
                    problems.append(f"{self.images.label(source)} {exc}")
            if problems:
                fallback = "" if pixels is not None else f": a {PLACEHOLDER_SLOT.get(slot, 'white')} placeholder is used"
                used = f", {self.images.label(source)} is used instead" if pixels is not None else ""
                self.warnings.append(f"/textures/{index}: {'; '.join(problems)}{used}{fallback}")
            if pixels is None:
                if not sources:
                    self.warnings.append(f"/textures/{index} has no image the viewer reads: "
                                         f"a {PLACEHOLDER_SLOT.get(slot, 'white')} placeholder is used")
                pixels = decode_image(PLACEHOLDERS[PLACEHOLDER_SLOT.get(slot, "occlusion")])  # occlusion's is white
            self.textures[key] = Texture(str(t.get("name", f"texture {index}")), pixels,
                                         _sampler(self.doc, t.get("sampler"), self.warnings))
        return self.textures[key]


def default_material() -> Material:
    """The material of a primitive without one, as glTF 2.0 defines it (3.9.6)."""
    return Material(name="default", base_color=(1.0, 1.0, 1.0, 1.0), metallic=1.0, roughness=1.0)

