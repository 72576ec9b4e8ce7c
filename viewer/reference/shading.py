"""A float64 CPU shading reference: the ray-cast G-buffer lit with the glTF 2.0 BRDF (Appendix B)
and KHR_lights_punctual, written from the specifications with numpy and sharing no code with the
shaders. It is the oracle for the HDR extremes (1e-6 to 1e6), where a GPU-side reference would
share the HDR target's format and so its rounding.

Scope: material factors only (textures are not sampled), the scene's own lights (not a procedural
rig), no AO, no shadows (compare with shadows.enabled = false), the ambient colour as a uniform
environment (lighting.environment = uniform). The model choices the renderer documents are mirrored: roughness at least
MIN_ROUGHNESS, n.v at least 1e-4, inverse square evaluated no closer than range / 1000, each
light's contribution and the screen pass's sum clamped to lighting.hdr_clamp.
"""

from __future__ import annotations

import numpy as np

from viewer.reference.ibl import environment_weights
from viewer.reference.raycast import WorldMesh, raycast_gbuffer
from viewer.scene.pose import Pose
from viewer.scene.model import Camera, Scene

MIN_ROUGHNESS = 0.03
MIN_DISTANCE_FRACTION = 1e-3


def _dot(a, b):
    return np.sum(a * b, axis=-1)


def _normalize(v):
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-300)


def brdf_cos(base, metallic, roughness, N, V, L):
    """(K, 3) BRDF times cos(theta_l); inputs are (K, ...) arrays."""
    n_dot_l = _dot(N, L)
    lit = n_dot_l > 0
    n_dot_l = np.maximum(n_dot_l, 0.0)
    n_dot_v = np.clip(_dot(N, V), 1e-4, 1.0)
    H = _normalize(L + V)
    n_dot_h = np.clip(_dot(N, H), 0.0, 1.0)
    v_dot_h = np.clip(_dot(V, H), 0.0, 1.0)
    a = np.maximum(roughness, MIN_ROUGHNESS) ** 2
    a2 = a * a
    f0 = 0.04 * (1 - metallic[:, None]) + base * metallic[:, None]
    F = f0 + (1 - f0) * ((1 - v_dot_h) ** 5)[:, None]
    d = n_dot_h ** 2 * (a2 - 1) + 1
    D = a2 / (np.pi * d * d)
    gv = n_dot_l * np.sqrt(n_dot_v ** 2 * (1 - a2) + a2)
    gl = n_dot_v * np.sqrt(n_dot_l ** 2 * (1 - a2) + a2)
    s = gv + gl
    vis = np.where(s > 0, 0.5 / np.where(s > 0, s, 1.0), 0.0)
    c_diff = base * (1 - metallic[:, None])
    diffuse = (1 - F) * c_diff / np.pi
    specular = F * (D * vis)[:, None]
    return np.where(lit[:, None], (diffuse + specular) * n_dot_l[:, None], 0.0)


def punctual_radiance(light, P, N, scale):
    """(K, 3) radiance arriving at P from a point or spot light, and the unit direction to it
    (turned towards the normal N closer than the inverse-square clamp, as the renderer does)."""
    to = np.asarray(light.position, np.float64) - P
    dist = np.linalg.norm(to, axis=-1)
    L = np.where(dist[:, None] > 0, to / np.maximum(dist, 1e-300)[:, None], [0.0, 1.0, 0.0])
    rng = float(light.range) if np.isfinite(light.range) and light.range > 0 else np.inf
    window = np.clip(1 - (dist / rng) ** 4, 0, 1) if np.isfinite(rng) else np.ones_like(dist)
    d = np.maximum(dist, rng * MIN_DISTANCE_FRACTION if np.isfinite(rng) else 1e-30)
    att = window / (d * d)
    if light.type == "spot":
        axis = _normalize(np.asarray(light.direction, np.float64))
        cos_outer, cos_inner = np.cos(light.outer_cone), np.cos(min(light.inner_cone, light.outer_cone))
        cone = np.clip((_dot(-L, axis) - cos_outer) / max(cos_inner - cos_outer, 1e-3), 0, 1)
        att = att * cone * cone
    min_d = rng * MIN_DISTANCE_FRACTION if np.isfinite(rng) else 0.0
    close = dist < min_d
    if close.any():
        t = (dist[close] / min_d)[:, None]
        bent = N[close] * (1 - t) + L[close] * t
        length = np.linalg.norm(bent, axis=-1, keepdims=True)
        L[close] = np.where(length > 1e-6, bent / np.maximum(length, 1e-300), N[close])
    return np.asarray(light.color, np.float64) * light.intensity * scale * att[:, None], L


def shade(scene: Scene, camera: Camera, size: tuple[int, int], settings, world: WorldMesh | None = None,
          pose: Pose | None = None) -> dict:
    """{"hdr": (H, W, 3) float64 linear radiance, "hit": (H, W) bool, plus the ray-cast G-buffer},
    with the scene in `pose` (default: scene.pose(0)) and its lights at the pose's time."""
    pose = pose or scene.pose(0.0)
    world = world or WorldMesh.of(scene, pose)
    g = raycast_gbuffer(scene, camera, size, world)
    hit = g["hit"]
    out = np.zeros(hit.shape + (3,))
    out[~hit] = np.clip(np.asarray(settings.render.background, np.float64), 0, settings.lighting.hdr_clamp)
    P, N = g["position"][hit], g["normal"][hit]
    V = _normalize(np.asarray(camera.position, np.float64) - P)
    mats = [pose.material(scene, int(m)) for m in world.material[g["triangle"][hit]]]  # animated factors too
    base = np.array([m.base_color[:3] for m in mats], np.float64).reshape(-1, 3)
    metallic = np.array([m.metallic for m in mats], np.float64)
    rough = np.array([m.roughness for m in mats], np.float64)
    emissive = np.array([np.asarray(m.emissive) * m.emissive_strength for m in mats], np.float64).reshape(-1, 3)
    light, scale, clamp = settings.lighting, settings.lighting.intensity_scale, settings.lighting.hdr_clamp
    screen = np.clip(emissive, 0, 65504.0)
    if light.ambient:  # a uniform environment of the ambient colour (lighting.environment = uniform)
        f0 = 0.04 * (1 - metallic[:, None]) + base * metallic[:, None]
        ambient = np.asarray(scene.ambient_color, np.float64) * scene.ambient_intensity * scale * light.environment_intensity
        weights = environment_weights(_dot(N, V), rough, f0, base * (1 - metallic[:, None]))
        screen = screen + weights * ambient
    lights = scene.lights_at(pose.time)
    for l in lights:
        if l.intensity <= 0:
            continue
        if l.type == "directional" and light.directional:
            L = np.broadcast_to(-_normalize(np.asarray(l.direction, np.float64)), P.shape)
            screen = screen + brdf_cos(base, metallic, rough, N, V, L) * (np.asarray(l.color) * l.intensity * scale)
    total = np.clip(screen, 0, clamp)
    if light.punctual:
        for l in lights:
            if l.type in ("point", "spot") and l.intensity > 0:
                radiance, L = punctual_radiance(l, P, N, scale)
                total = total + np.clip(brdf_cos(base, metallic, rough, N, V, L) * radiance, 0, clamp)
    out[hit] = total
    return {**g, "hdr": out}
