"""An upper bound on the HDR radiance any pixel of a frame can hold, for bloom's "not needed" rule.

Bloom's bright pass (shaders/bloom.frag) gives exactly zero for a pixel whose brightest channel,
times exposure, is at most `threshold - knee`, and emission always glows. So bloom can be skipped
without changing a single pixel when the scene has no emission and no pixel can get brighter than
that. The bound follows the shading code term by term (shaders/common/brdf.glsl):

* directional light of irradiance E, GGX alpha a = roughness^2:
  brdf * cos <= c_diff / pi + F * D * V * cos <= albedo / pi + 1 * 1 / (pi a^2) * 0.5 / a,
  since D <= 1 / (pi a^2) and V * cos(theta_l) <= 0.5 / a (the height-correlated Smith term);
* an environment of radiance at most A (shaders/common/environment.glsl): the weights of its
  prefiltered radiance and irradiance sum to at most 1 (energy is conserved), and both are
  averages of texels at most A (the SH9 irradiance may ring above that: the bound takes
  (albedo + ENV_BRDF_MAX) * A, twice the largest texel);
* the background colour as it is;
* point and spot lights: no useful bound, since a surface may come as close as range / 1000 to
  one (the inverse-square clamp), so any punctual light keeps bloom.

Blended (transparent) surfaces composite `over` what is behind them, which never exceeds the
larger of the two. Everything is clamped to lighting.hdr_clamp by the shaders.
"""

from __future__ import annotations

import math

import numpy as np

MIN_ROUGHNESS = 0.03  # as in shaders/common/brdf.glsl
# The shading arithmetic is float32 (the HDR target is RGBA32F) and may round a value up by a few
# ulps (2^-24 each); this relative margin is far above that, and keeps the bound a bound.
ROUNDING_MARGIN = 1.0 + 2.0 ** -10
ENV_BRDF_MAX = 1.0  # max of the environment's weights over F0, roughness and n.v; tests check it


def material_bounds(scene) -> tuple[float, float]:
    """(largest base-colour factor channel, smallest roughness) over the materials in use.

    The base colour factor bounds the textured colour from above (texels are at most 1), and the
    roughness factor times the metal-rough texture's darkest green texel bounds it from below
    (filtering only averages texels). Both hold with textures on or off."""
    used = {scene.meshes[i.mesh].material for i in scene.instances}
    if not used:
        return 0.0, 1.0
    albedo, rough = 0.0, 1.0
    for m in scene.materials_over_clip(sorted(used)):  # every value an animated material takes
        albedo = max(albedo, float(max(m.base_color[:3])))
        r = float(m.roughness)
        if m.metallic_roughness_texture is not None:
            r *= float(np.min(m.metallic_roughness_texture.pixels[..., 1])) / 255.0
        rough = min(rough, r)
    return albedo, rough


def brdf_peak(albedo: float, roughness: float) -> float:
    """Upper bound of brdf * cos(theta_l) over all directions, per unit irradiance."""
    a = max(roughness, MIN_ROUGHNESS) ** 2
    return albedo / math.pi + 1.0 / (2.0 * math.pi * a ** 3)


def peak_radiance(traits, settings) -> float | None:
    """The brightest linear HDR value (max channel) a pixel can reach before exposure, or None
    where there is no bound (emission, point or spot lights)."""
    light = settings.lighting
    if traits.emissive or (traits.punctual_lights and light.punctual):
        return None
    scale = float(light.intensity_scale)
    lit = 0.0
    if light.directional:
        lit += traits.directional_irradiance * scale * brdf_peak(traits.albedo_max, traits.roughness_min)
    if light.ambient:
        lit += traits.ambient_radiance * scale * (traits.albedo_max + ENV_BRDF_MAX)
    background = float(max(settings.render.background))
    return min(max(lit, background), float(light.hdr_clamp)) * ROUNDING_MARGIN
