"""The material extensions of glTF beyond metallic-roughness, as plain data.

Each feature is a small dataclass with the extension's factors, held by a Material (None: the
material does not use it). Its textures live in the Material's `feature_textures` under the
names of FEATURE_SLOTS, each with the UV set and KHR_texture_transform of its textureInfo, as
the core slots have them. A feature counts (`active`) only where it can change a pixel: a
clearcoat of factor 0, a sheen of colour 0, a specular of factor 1 and colour 1 at ior 1.5 are
the core material exactly, and the frame plan gives them no G-buffer channel.

- KHR_materials_clearcoat: a second, dielectric GGX lobe (ior 1.5) on top, with its own
  roughness and normal map; it attenuates what is below by its Fresnel.
- KHR_materials_sheen: a Charlie-distribution lobe for cloth, with its colour and roughness; it
  scales the base by one minus its directional albedo.
- KHR_materials_specular and KHR_materials_ior: the dielectric F0 (from the ior, tinted by the
  specular colour) and F90 (the specular factor).
- KHR_materials_iridescence: a thin film (its ior and thickness) over the base, whose Fresnel
  replaces the base's.
- KHR_materials_anisotropy: GGX stretched along a direction rotated in the tangent plane.
- KHR_materials_unlit: the base colour alone, no light.
- KHR_materials_pbrSpecularGlossiness: the older specular workflow: diffuse colour, specular
  colour (F0) and glossiness (1 - roughness), shaded as the extension defines it.
- KHR_materials_transmission: the part of the diffuse lobe that is light through the surface;
  such a surface is drawn after the opaque frame and looks through a copy of it.
- KHR_materials_diffuse_transmission: the part of the diffuse lobe that is scattered through a
  thin surface (a leaf, paper): lit from behind, with a colour of its own.
- KHR_materials_volume (and KHR_materials_dispersion): the surface bounds a medium, of a
  thickness in the mesh's own units, absorbing by Beer-Lambert over an attenuation distance in
  world units, refracting by the material's ior (per channel, from the Abbe number, with
  dispersion).
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(eq=False)
class Clearcoat:
    factor: float = 0.0
    roughness: float = 0.0
    normal_scale: float = 1.0

    def active(self, textures: dict) -> bool:
        return self.factor > 0.0


@dataclass(eq=False)
class Sheen:
    color: tuple = (0.0, 0.0, 0.0)  # linear
    roughness: float = 0.0

    def active(self, textures: dict) -> bool:
        return max(self.color) > 0.0


@dataclass(eq=False)
class Specular:
    """KHR_materials_specular with the material's KHR_materials_ior."""

    factor: float = 1.0
    color: tuple = (1.0, 1.0, 1.0)  # linear
    ior: float = 1.5

    def active(self, textures: dict) -> bool:
        return (self.factor != 1.0 or tuple(self.color) != (1.0, 1.0, 1.0) or self.ior != 1.5
                or "specular" in textures or "specular_color" in textures)


@dataclass(eq=False)
class Iridescence:
    factor: float = 0.0
    ior: float = 1.3
    thickness_min: float = 100.0  # nanometres
    thickness_max: float = 400.0

    def active(self, textures: dict) -> bool:
        return self.factor > 0.0


@dataclass(eq=False)
class Anisotropy:
    strength: float = 0.0
    rotation: float = 0.0  # radians, in the tangent plane, counter-clockwise from the tangent

    def active(self, textures: dict) -> bool:
        return self.strength > 0.0


@dataclass(eq=False)
class SpecularGlossiness:
    diffuse: tuple = (1.0, 1.0, 1.0, 1.0)  # linear RGBA (the base colour slot holds diffuseTexture)
    specular: tuple = (1.0, 1.0, 1.0)  # linear F0
    glossiness: float = 1.0

    def active(self, textures: dict) -> bool:
        return True


@dataclass(eq=False)
class Transmission:
    factor: float = 0.0

    def active(self, textures: dict) -> bool:
        return self.factor > 0.0


@dataclass(eq=False)
class Volume:
    thickness: float = 0.0  # in the mesh's units: the node's scale applies
    attenuation_distance: float = math.inf  # in world units; inf: no absorption
    attenuation_color: tuple = (1.0, 1.0, 1.0)  # linear: what is left after attenuation_distance
    dispersion: float = 0.0  # KHR_materials_dispersion: 20 / the Abbe number, 0: none

    def active(self, textures: dict) -> bool:
        return self.thickness > 0.0

    def absorption(self) -> tuple:
        """Beer-Lambert's coefficient per world unit, per channel: -ln(colour) / distance."""
        if not math.isfinite(self.attenuation_distance):
            return (0.0, 0.0, 0.0)
        # (a channel of colour 0 absorbs all of itself over any path: infinite, bounded on upload)
        return tuple(-math.log(float(c)) / self.attenuation_distance if c > 0.0 else math.inf for c in self.attenuation_color)


@dataclass(eq=False)
class DiffuseTransmission:
    factor: float = 0.0
    color: tuple = (1.0, 1.0, 1.0)  # linear, independent of the base colour

    def active(self, textures: dict) -> bool:
        return self.factor > 0.0


FEATURES = ("specular", "clearcoat", "sheen", "iridescence", "anisotropy", "spec_gloss", "diffuse_transmission", "unlit",
            "transmission", "volume")

# The textures the features add: name -> (glTF extension, textureInfo key, colour texture?). Their
# channels are the extensions': clearcoat R, clearcoat roughness G, sheen colour RGB, sheen
# roughness A, specular A, specular colour RGB, iridescence R, thickness G, anisotropy RG
# direction and B strength, specular-glossiness RGB specular and A glossiness, transmission R,
# volume thickness G, diffuse transmission A and its colour RGB.
FEATURE_SLOTS = {
    "clearcoat": ("KHR_materials_clearcoat", "clearcoatTexture", False),
    "clearcoat_roughness": ("KHR_materials_clearcoat", "clearcoatRoughnessTexture", False),
    "clearcoat_normal": ("KHR_materials_clearcoat", "clearcoatNormalTexture", False),
    "sheen_color": ("KHR_materials_sheen", "sheenColorTexture", True),
    "sheen_roughness": ("KHR_materials_sheen", "sheenRoughnessTexture", False),
    "specular": ("KHR_materials_specular", "specularTexture", False),
    "specular_color": ("KHR_materials_specular", "specularColorTexture", True),
    "iridescence": ("KHR_materials_iridescence", "iridescenceTexture", False),
    "iridescence_thickness": ("KHR_materials_iridescence", "iridescenceThicknessTexture", False),
    "anisotropy": ("KHR_materials_anisotropy", "anisotropyTexture", False),
    "specular_glossiness": ("KHR_materials_pbrSpecularGlossiness", "specularGlossinessTexture", True),
    "transmission": ("KHR_materials_transmission", "transmissionTexture", False),
    "thickness": ("KHR_materials_volume", "thicknessTexture", False),
    "diffuse_transmission": ("KHR_materials_diffuse_transmission", "diffuseTransmissionTexture", False),
    "diffuse_transmission_color": ("KHR_materials_diffuse_transmission", "diffuseTransmissionColorTexture", True),
}
