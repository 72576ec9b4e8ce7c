"""`viewer bench materials`: the glTF material extensions against their float64 reference, and
what each costs.

- Direct light: demo:materials lit by its key light alone (no environment, shadows or AO) against
  viewer/reference/material_brdf.py evaluated at the ray-cast surface of every pixel (the
  reference shares no shader code). Per feature (a row of spheres): the error relative to the
  pixel's brightness, p50, p99, the worst pixel and where it is.
- Environment light: sampled pixels of each row lit by the studio environment alone, against a
  Monte Carlo integral of the same reference BRDF over the environment map. This measures the
  split sum and its approximations (the sheen lit by irradiance, the film at n.v).
- White furnace: a sphere in radiance 1 everywhere: clearcoat over a rough white metal, sheen
  over a white Lambertian base, both; no pixel may reflect more than 1, and each stays within 2 %
  of the reference's own albedo at its view angle.
- Cost: a frame filled by one material with the feature and without it, at two sizes: ms of the
  G-buffer and the lighting passes (fenced medians of interleaved rounds; the ratio to the plain
  frame paired round by round), and the G-buffer's bytes per pixel.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from viewer.bench.common import Rows, figure, markdown_table, median_of, progress, renderer_session, summed_ms, timed_frames
from viewer.render.settings import Settings, without_filters

FEATURES = ("clearcoat", "sheen", "specular", "iridescence", "anisotropy", "spec_gloss", "unlit")
ROWS = ("core",) + FEATURES  # core: each row's base sphere, the core BRDF alone (what the features add to)


def row_label(material) -> str:
    """A demo:materials material's table row: its feature, or "core" for a row's base sphere."""
    feature, _, rest = material.name.partition(" ")
    return "core" if rest == "base" else feature


LIGHTING_PASSES = ("screen_lighting", "light_volumes", "tiled_lighting")
ERROR_FLOOR = 0.05  # relative errors are taken against max(reference, this): dark pixels count absolutely


# ---- the reference surface of a pixel ----------------------------------------------------------------

def reference_surfaces(scene, world, gbuffer: dict, hit: np.ndarray):
    """material_brdf.Surface at the ray-cast hits: each pixel's material (factors: demo:materials
    has no textures), the ray-cast normal, and the anisotropy direction from the mesh's own
    tangents interpolated at the hit (as the GPU interpolates them)."""
    from viewer.reference import material_brdf as mb

    tri = gbuffer["triangle"][hit]
    mats = [scene.materials[int(m)] for m in world.material[tri]]
    N = gbuffer["normal"][hit]
    fields = {k: [] for k in ("base_color", "metallic", "roughness", "specular_factor", "specular_color", "ior", "clearcoat",
                              "clearcoat_roughness", "sheen_color", "sheen_roughness", "iridescence", "iridescence_ior",
                              "iridescence_thickness", "anisotropy", "unlit", "specular_glossiness")}
    for m in mats:
        spec, sg = m.specular, m.spec_gloss
        fields["base_color"].append(m.base_color[:3] if sg is None else np.asarray(sg.diffuse[:3]) * (1.0 - max(sg.specular)))
        fields["metallic"].append(0.0 if sg is not None else m.metallic)
        fields["roughness"].append(1.0 - sg.glossiness if sg is not None else m.roughness)
        fields["specular_factor"].append(1.0 if spec is None else spec.factor)
        fields["specular_color"].append(sg.specular if sg is not None else (1.0, 1.0, 1.0) if spec is None else spec.color)
        fields["ior"].append(0.0 if sg is not None else 1.5 if spec is None else spec.ior)
        fields["clearcoat"].append(0.0 if m.clearcoat is None else m.clearcoat.factor)
        fields["clearcoat_roughness"].append(0.0 if m.clearcoat is None else m.clearcoat.roughness)
        fields["sheen_color"].append((0.0, 0.0, 0.0) if m.sheen is None else m.sheen.color)
        fields["sheen_roughness"].append(0.0 if m.sheen is None else m.sheen.roughness)
        fields["iridescence"].append(0.0 if m.iridescence is None else m.iridescence.factor)
        fields["iridescence_ior"].append(1.3 if m.iridescence is None else m.iridescence.ior)
        fields["iridescence_thickness"].append(400.0 if m.iridescence is None else m.iridescence.thickness_max)
        fields["anisotropy"].append(0.0 if m.anisotropy is None else m.anisotropy.strength)
        fields["unlit"].append(m.unlit)
        fields["specular_glossiness"].append(sg is not None)  # its diffuse weighted per channel
    T = _tangents(scene, world, tri, gbuffer["position"][hit])
    rotation = np.array([0.0 if m.anisotropy is None else m.anisotropy.rotation for m in mats])
    B = np.cross(N, T)
    direction = np.cos(rotation)[:, None] * T + np.sin(rotation)[:, None] * B
    return mb.Surface.make(len(mats), normal=N, anisotropy_direction=direction,
                           **{k: np.asarray(v, np.float64 if k not in ("unlit", "specular_glossiness") else bool)
                              for k, v in fields.items()}), mats


def _tangents(scene, world, tri: np.ndarray, points: np.ndarray) -> np.ndarray:
    """World tangents of the meshes at points on triangles `tri` of the WorldMesh (its triangles
    are the instances' in order: each instance's mesh tangents, moved by its matrix)."""
    import trimesh

    corners = []
    hidden = scene.pose(0.0).hidden
    for k, inst in enumerate(scene.instances):  # as reference/raycast.py's WorldMesh.of lists them
        mesh = scene.meshes[inst.mesh]
        if mesh.triangle_count == 0 or scene.materials[mesh.material].alpha_mode == "BLEND" or k in hidden:
            continue
        t = mesh.tangents[:, :3].astype(np.float64) @ np.asarray(inst.matrix, np.float64)[:3, :3].T
        corners.append(t[mesh.indices.astype(np.int64)])
    corners = np.concatenate(corners)[tri]
    bary = trimesh.triangles.points_to_barycentric(world.mesh.triangles[tri], points)
    t = np.einsum("kc,kcd->kd", bary, corners)
    return t / np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-300)


# ---- direct light --------------------------------------------------------------------------------------

def direct_settings() -> Settings:
    s = without_filters()
    s.lighting.ambient = False
    s.shadows.enabled = False
    s.ssao.enabled = False
    return s


def direct_light_rows(renderer, scene, camera) -> tuple[list[dict], dict]:
    """Per feature row of demo:materials: GPU HDR against the reference under the key light."""
    from viewer.reference import material_brdf as mb
    from viewer.reference.raycast import WorldMesh, raycast_gbuffer

    size = renderer.size
    s = direct_settings()
    frame = renderer.render(scene, camera, s)
    gpu = frame.target("hdr")[..., :3].astype(np.float64)
    world = WorldMesh.of(scene, scene.pose(0.0))
    g = raycast_gbuffer(scene, camera, size, world)
    hit = g["hit"] & (frame.target("vdepth") > 0)
    surface, mats = reference_surfaces(scene, world, g, hit)
    P = g["position"][hit]
    V = np.asarray(camera.position, np.float64) - P
    V /= np.linalg.norm(V, axis=1, keepdims=True)
    ref = np.zeros_like(P)
    for light in scene.directional_at(0.0):
        L = np.broadcast_to(-np.asarray(light.direction, np.float64) / np.linalg.norm(light.direction), P.shape)
        radiance = np.asarray(light.color, np.float64) * light.intensity * s.lighting.intensity_scale
        ref += mb.brdf_cos(surface, V, L, iridescence_angle="NdotV") * radiance
    ref = np.where(surface.unlit[:, None], surface.base_color, ref)
    # Edges of spheres: the GPU's pixel may be a neighbour's surface; both must hit the same material.
    err = np.abs(gpu[hit] - ref).max(axis=1) / np.maximum(ref.max(axis=1), ERROR_FLOOR)
    ys, xs = np.nonzero(hit)
    names = np.array([row_label(m) for m in mats])
    inner = _inner(hit)[hit]
    rows, worst = [], {}
    for feature in ROWS:
        pick = (names == feature) & inner
        if not pick.any():
            continue
        e = err[pick]
        k = int(np.argmax(e))
        y, x = int(ys[pick][k]), int(xs[pick][k])
        rows.append({"feature": feature, "pixels": int(pick.sum()), "p50": float(np.percentile(e, 50)),
                     "p99": float(np.percentile(e, 99)), "max": float(e.max()), "worst_xy": f"{x},{y}",
                     "worst_gpu": float(gpu[y, x].max()), "worst_ref": float(ref[pick][k].max())})
        worst[feature] = (x, y)
    image = np.zeros(hit.shape)
    image[hit] = err
    return rows, {"error": image, "worst": worst}


def _inner(hit: np.ndarray) -> np.ndarray:
    """Covered pixels away from silhouettes (where a pixel's centre may land on either side)."""
    from scipy import ndimage

    return ndimage.binary_erosion(hit, iterations=2)


# ---- environment light -----------------------------------------------------------------------------------

def model_environment_terms(sub, V, radiance_fn, samples: int) -> np.ndarray:
    """What the renderer's image-based model changes in the specifications' single-scattering
    BRDF (shaders/common/environment.glsl, as viewer/reference/ibl.py states it for the core):
    Fdez-Aguera's multiple scattering, a lobe of energy F_ms E_ms spread like a diffuse one, and
    the diffuse weighted by what the specular lobe does not reflect, 1 - max(F_ss E_ss) - F_ms E_ms
    (per channel for specular-glossiness), where the BRDF weights it by 1 - max(F) (1 - F). Both
    from the reference's own integrals of the base lobe (anisotropy included): E_ss = A + B its
    albedo for F = 1 (a white metal), B for F0 = 0 (a black one), the BRDF's diffuse weight as the
    albedo of a white dielectric less a black one's, and the irradiance by quadrature; F0 and F90 the base's (the dielectric's from ior and
    specular, mixed with the metal's by metallic), seen through a clearcoat. Without this term a
    rough white metal reflects exactly 1 on the GPU and 0.5 to 0.9 in the reference, and the
    table would measure that choice of model rather than the split sum and its lobes."""
    from viewer.reference import material_brdf as mb

    n = len(sub)
    plain = dict(clearcoat=np.zeros(n), sheen_color=np.zeros_like(sub.base_color), iridescence=np.zeros(n),
                 unlit=np.zeros(n, bool))

    def albedo(**given):
        return mb.directional_albedo(replace(sub, **plain, **given), V, samples=samples, method="lattice")

    ones, zeros = np.ones_like(sub.base_color), np.zeros_like(sub.base_color)
    e_ss = albedo(base_color=ones, metallic=np.ones(n))[:, :1]
    b = albedo(base_color=zeros, metallic=np.ones(n))[:, :1]
    a = e_ss - b
    dielectric_black = albedo(base_color=zeros, metallic=np.zeros(n))
    w_brdf = albedo(base_color=ones, metallic=np.zeros(n)) - dielectric_black
    irradiance = mb.environment(replace(sub, **plain, base_color=ones, metallic=np.zeros(n), specular_factor=np.zeros(n)), V,
                                radiance_fn, samples=samples, method="lattice")  # a white Lambertian surface
    m = sub.metallic[:, None]
    f0_dielectric = np.minimum(mb.dielectric_f0(sub.ior)[:, None] * sub.specular_color, 1.0) * sub.specular_factor[:, None]
    dielectric_ss = f0_dielectric * a + sub.specular_factor[:, None] * b
    fss_ess = (1 - m) * dielectric_ss + m * (sub.base_color * a + b)
    f0 = (1 - m) * f0_dielectric + m * sub.base_color
    f_avg = f0 + (1 - f0) / 21
    fms_ems = fss_ess * f_avg / (1 - (1 - e_ss) * f_avg) * (1 - e_ss)
    left = np.where(sub.specular_glossiness[:, None], dielectric_ss, dielectric_ss.max(axis=1, keepdims=True))  # per channel for spec-gloss
    w_model = np.maximum(1 - left - fms_ems, 0.0)
    c_diff = sub.base_color * (1 - m)
    under_coat = 1.0 - np.where(sub.clearcoat > 0, mb.clearcoat_weight(sub, V), 0.0)
    delta = (fms_ems + c_diff * (w_model - w_brdf)) * irradiance * under_coat[:, None] * sheen_kept(sub, V)[:, None]
    return np.where(sub.unlit[:, None], 0.0, delta)


def sheen_kept(sub, V, order: int = 24) -> np.ndarray:
    """What a base keeps under a sheen in a uniform light, 1 - max(colour) x the cosine-weighted
    mean over light directions of max(E(v), E(l)), from the reference's own E (1 without a sheen):
    the renderer's model terms lie in the base, so the sheen scales them as it scales the base."""
    from viewer.reference import material_brdf as mb

    c = sub.sheen_color.max(axis=1)
    out = np.ones(len(sub))
    k = np.flatnonzero(c > 0)
    if len(k):
        x, w = np.polynomial.legendre.leggauss(order)
        mu = 0.5 * (x + 1.0)
        r = sub.sheen_roughness[k]
        e_v = mb.sheen_albedo(np.clip(np.einsum("ij,ij->i", sub.normal[k], V[k]), 1e-4, 1.0), r)
        e_l = mb.sheen_albedo(np.broadcast_to(mu, (len(k), order)), np.broadcast_to(r[:, None], (len(k), order)))
        out[k] = np.maximum(1.0 - c[k] * (np.maximum(e_v[:, None], e_l) @ (0.5 * w * 2.0 * mu)), 0.0)
    return out


def environment_rows(renderer, scene, camera, pixels: int = 120, samples: int = 4096, seed: int = 0) -> list[dict]:
    """Per feature row: the studio environment alone, GPU against Monte Carlo of the reference."""
    from viewer.reference import material_brdf as mb
    from viewer.reference.raycast import WorldMesh, raycast_gbuffer
    from viewer.scene.environment import frame_environment, sample_bilinear

    from viewer.bench.ibl import environment_only

    s = environment_only("studio", ssao__enabled=False)
    frame = renderer.render(scene, camera, s)
    gpu = frame.target("hdr")[..., :3].astype(np.float64)
    env = frame_environment(scene, s)
    radiance = env.pixels.astype(np.float64) * s.lighting.environment_intensity * s.lighting.intensity_scale
    world = WorldMesh.of(scene, scene.pose(0.0))
    g = raycast_gbuffer(scene, camera, renderer.size, world)
    hit = g["hit"] & (frame.target("vdepth") > 0) & _inner(g["hit"])
    surface, mats = reference_surfaces(scene, world, g, hit)
    names = np.array([row_label(m) for m in mats])
    ys, xs = np.nonzero(hit)
    P = g["position"][hit]
    rng = np.random.default_rng(seed)
    rows = []
    for feature in ROWS:
        idx = np.flatnonzero(names == feature)
        if not len(idx):
            continue
        idx = rng.choice(idx, size=min(pixels, len(idx)), replace=False)
        sub = surface.take(idx)
        V = np.asarray(camera.position, np.float64) - P[idx]
        V /= np.linalg.norm(V, axis=1, keepdims=True)
        sky = lambda d: sample_bilinear(radiance, d)  # noqa: E731
        ref = mb.environment(sub, V, sky, samples=samples, rng=rng, iridescence_angle="NdotV")
        ref = ref + model_environment_terms(sub, V, sky, samples // 4)
        ref = np.where(sub.unlit[:, None], sub.base_color, ref)
        e = np.abs(gpu[ys[idx], xs[idx]] - ref).max(axis=1) / np.maximum(ref.max(axis=1), ERROR_FLOOR)
        rows.append({"feature": feature, "pixels": len(idx), "p50": float(np.percentile(e, 50)),
                     "p99": float(np.percentile(e, 99)), "max": float(e.max())})
    return rows


# ---- the white furnace -------------------------------------------------------------------------------------

FURNACE = {  # label -> Material keyword arguments (viewer.scene.material_features objects)
    "clearcoat over rough white metal": lambda mf: dict(base_color=(1, 1, 1, 1), metallic=1.0, roughness=0.6,
                                                        clearcoat=mf.Clearcoat(factor=1.0, roughness=0.2)),
    "sheen over white Lambertian": lambda mf: dict(base_color=(1, 1, 1, 1), metallic=0.0, roughness=0.6,
                                                   specular=mf.Specular(factor=0.0),
                                                   sheen=mf.Sheen(color=(1.0, 1.0, 1.0), roughness=0.5)),
    "clearcoat over sheen over Lambertian": lambda mf: dict(base_color=(1, 1, 1, 1), metallic=0.0, roughness=0.6,
                                                            specular=mf.Specular(factor=0.0),
                                                            sheen=mf.Sheen(color=(1.0, 1.0, 1.0), roughness=0.5),
                                                            clearcoat=mf.Clearcoat(factor=1.0, roughness=0.2)),
}


def furnace_scene(material: dict):
    from viewer.scene import shapes
    from viewer.scene.demos import SceneBuilder
    from viewer.scene.model import Camera

    b = SceneBuilder("furnace")
    b.add(b.material("ball", **material), shapes.sphere(1.0, 96, 48))
    scene = b.build()
    scene.lights = []
    scene.ambient_color, scene.ambient_intensity = (1.0, 1.0, 1.0), 1.0
    scene.camera = Camera(position=(0.0, 0.0, 3.2), target=(0.0, 0.0, 0.0), fov_y=45.0, near=0.1, far=10.0)
    return scene


def furnace_reference(surface, V, samples: int) -> np.ndarray:
    """The model's own albedo under radiance 1 at each view. The reference BRDF is single
    scattering, as the specifications write it; the renderer's base (the core material) adds
    Fdez-Aguera's multiple scattering, which makes a white metal reflect exactly 1 at every
    roughness. So a metal base is taken at that model's albedo (reference/ibl.py's
    environment_weights, from its own Monte Carlo table) and the layers above it from the
    reference: clearcoat adds its lobe and scales what is under it by 1 - clearcoat Fc(Nc.V),
    a function of V alone. Dielectric bases (here Lambertian, with or without sheen) are the
    reference's directional albedo as it stands."""
    from viewer.reference import ibl
    from viewer.reference import material_brdf as mb

    ref = mb.directional_albedo(surface, V, samples=samples, method="lattice")
    metal = surface.metallic >= 1.0
    if metal.any():
        sub = surface.take(np.nonzero(metal)[0])
        coat = mb.directional_albedo(sub, V[metal], samples=samples, method="lattice", part="clearcoat")
        n_dot_v = np.sum(sub.normal * V[metal], axis=1)
        base = ibl.environment_weights(n_dot_v, sub.roughness, sub.base_color, np.zeros_like(sub.base_color))
        under_coat = 1.0 - np.where(sub.clearcoat > 0, mb.clearcoat_weight(sub, V[metal]), 0.0)
        ref[metal] = coat + under_coat[:, None] * base
    return ref


def furnace_rows(renderer, pixels: int = 200, samples: int = 4096) -> list[dict]:
    """Radiance 1 everywhere: GPU pixels against the reference's directional albedo at each
    pixel's normal and view (lattice rule: the same numbers every run)."""
    from viewer.bench.ibl import environment_only
    from viewer.reference import material_brdf as mb
    from viewer.reference.raycast import WorldMesh, raycast_gbuffer
    from viewer.scene import material_features as mf

    rows = []
    for label, make in FURNACE.items():
        scene = furnace_scene(make(mf))
        frame = renderer.render(scene, None, environment_only("uniform", ssao__enabled=False))
        hdr = frame.target("hdr")[..., :3].astype(np.float64)
        world = WorldMesh.of(scene, scene.pose(0.0))
        g = raycast_gbuffer(scene, scene.camera, renderer.size, world)
        hit = g["hit"] & (frame.target("vdepth") > 0) & _inner(g["hit"])
        ys, xs = np.nonzero(hit)
        pick = np.random.default_rng(0).choice(len(ys), size=min(pixels, len(ys)), replace=False)
        sub = np.zeros_like(hit)
        sub[ys[pick], xs[pick]] = True
        surface, _ = reference_surfaces(scene, world, g, sub)
        V = np.asarray(scene.camera.position, np.float64) - g["position"][sub]
        V /= np.linalg.norm(V, axis=1, keepdims=True)
        ref = furnace_reference(surface, V, samples)
        gpu = hdr[sub]
        rel = np.abs(gpu - ref).max(axis=1) / np.maximum(ref.max(axis=1), 1e-3)
        rows.append({"material": label, "pixels": int(len(pick)), "gpu_max": float(hdr[hit].max()),
                     "gpu_mean": float(hdr[hit].mean()), "ref_max": float(ref.max()), "rel_p99": float(np.percentile(rel, 99)),
                     "rel_max": float(rel.max())})
    return rows


# ---- cost --------------------------------------------------------------------------------------------------

def filled_scene(material: dict, plain_half: dict | None = None):
    """A frame filled by one material: a quad across the whole view, and the key light; with
    `plain_half`, the left half of the frame is that material instead (the feature mask's case)."""
    from viewer.scene import shapes
    from viewer.scene.demos import SceneBuilder
    from viewer.scene.model import Camera, Light

    b = SceneBuilder("filled")
    if plain_half is None:
        b.add(b.material("wall", **material), shapes.quad((-4, -3, 0), (8, 0, 0), (0, 6, 0), 1, (1, 1)))
    else:
        b.add(b.material("plain", **plain_half), shapes.quad((-4, -3, 0), (4, 0, 0), (0, 6, 0), 1, (1, 1)))
        b.add(b.material("wall", **material), shapes.quad((0, -3, 0), (4, 0, 0), (0, 6, 0), 1, (1, 1)))
    scene = b.build()
    scene.lights = [Light("directional", (1.0, 0.97, 0.92), 2.0, direction=(-0.3, -0.4, -0.87))]
    scene.environment = "studio"
    scene.camera = Camera(position=(0.0, 0.0, 2.0), target=(0.0, 0.0, 0.0), fov_y=60.0, near=0.1, far=10.0)
    return scene


COST = {
    "none": lambda mf: {},
    "clearcoat": lambda mf: {"clearcoat": mf.Clearcoat(factor=1.0, roughness=0.1)},
    "sheen": lambda mf: {"sheen": mf.Sheen(color=(1.0, 1.0, 1.0), roughness=0.5)},
    "specular": lambda mf: {"specular": mf.Specular(factor=0.7, color=(1.0, 0.8, 0.6), ior=1.8)},
    "iridescence": lambda mf: {"iridescence": mf.Iridescence(factor=1.0)},
    "anisotropy": lambda mf: {"anisotropy": mf.Anisotropy(strength=0.8)},
    "spec_gloss": lambda mf: {"spec_gloss": mf.SpecularGlossiness(specular=(0.2, 0.2, 0.2), glossiness=0.7)},
    "all layers": lambda mf: {"clearcoat": mf.Clearcoat(factor=1.0, roughness=0.1), "sheen": mf.Sheen(color=(1, 1, 1), roughness=0.5),
                              "iridescence": mf.Iridescence(factor=1.0), "anisotropy": mf.Anisotropy(strength=0.8),
                              "specular": mf.Specular(factor=0.7)},
}


def cost_rows(renderer, frames: int) -> list[dict]:
    from viewer.render import gbuffer
    from viewer.scene import material_features as mf

    base = dict(base_color=(0.6, 0.3, 0.2, 1.0), metallic=0.0, roughness=0.5)
    s = Settings()
    s.profile.fence = True
    # The passes after lighting read its output whatever the material: off, so that more frames
    # fit the same time and the machine's noise averages out (the lighting pass reads a white AO).
    s.ssao.enabled = s.bloom.enabled = False
    s.aa.mode = "none"
    one_program = s.copy()
    one_program.materials.feature_mask = False
    # A renderer of its own for the one-program rows: the two settings plan the depth target apart.
    second = type(renderer)(renderer.ctx, renderer.size)
    scenes = {name: (filled_scene({**base, **make(mf)}), s, renderer) for name, make in COST.items()}
    for name in ("clearcoat", "sheen"):  # half the frame: with the feature mask, its program runs there alone
        half = filled_scene({**base, **COST[name](mf)}, plain_half=base)
        scenes[f"{name}, half the frame"] = (half, s, renderer)
        scenes[f"{name}, half the frame, one program"] = (half, one_program, second)
    frames = 3 * frames
    timed = {name: [] for name in scenes}
    try:
        for _ in range(frames):  # interleaved: the machine's drift falls on every row alike
            for name, (sc, settings, r) in scenes.items():
                timed[name] += timed_frames(r, sc, None, settings, 1, warmup=1 if not timed[name] else 0)
    finally:
        second.release()
    plain = [summed_ms(f, LIGHTING_PASSES) for f in timed["none"]]
    rows = []
    for name, frames_ in timed.items():
        # the ratio paired round by round (one round's frames ran within a second of each other),
        # then its median: what the machine's slow swings do to both sides cancels
        paired = [summed_ms(f, LIGHTING_PASSES) / max(p, 1e-9) for f, p in zip(frames_, plain)]
        rows.append({"feature": name, "size": f"{renderer.size[0]}x{renderer.size[1]}",
                     "bytes_per_pixel": gbuffer.bytes_per_pixel(scenes[name][1], frames_[-1].plan.live, frames_[-1].plan.traits),
                     "gbuffer_ms": median_of(frames_, ("gbuffer",)), "lighting_ms": median_of(frames_, LIGHTING_PASSES),
                     "lighting_vs_none": float(np.median(paired)),
                     "lighting_vs_none_iqr": [float(q) for q in np.percentile(paired, [25, 75])]})
    return rows


# ---- the command --------------------------------------------------------------------------------------------

def main(args) -> int:
    from viewer.cli import parse_size
    from viewer.scene import load_scene

    size = parse_size(args.size)
    scene = load_scene("demo:materials")
    report: dict = {}
    small = (320, 180)
    with renderer_session(small) as r:
        progress("direct light against the float64 reference ...")
        camera = scene.default_camera(small[0] / small[1])
        report["direct"], maps = direct_light_rows(r, scene, camera)
        progress("environment light against Monte Carlo ...")
        report["environment"] = environment_rows(r, scene, camera)
    with renderer_session((192, 192)) as r:
        progress("white furnace ...")
        report["furnace"] = furnace_rows(r)
    cost = Rows()
    for s in (size, small):
        with renderer_session(s) as r:
            progress(f"cost at {s[0]}x{s[1]} ...")
            cost += cost_rows(r, args.frames)
    report["cost"] = cost
    print("## Direct light (the key light alone) against the float64 reference, demo:materials at 320x180\n")
    print(markdown_table(report["direct"], [("feature", "feature", "s"), ("pixels", "pixels", "d"), ("p50", "p50", ".4f"),
                                            ("p99", "p99", ".4f"), ("max", "max", ".4f"), ("worst_xy", "worst pixel x,y", "s"),
                                            ("worst_gpu", "GPU there", ".4f"), ("worst_ref", "reference", ".4f")]))
    print(f"\nerror: max over channels of |GPU - reference| / max(reference, {ERROR_FLOOR}); silhouettes left out")
    print("\n## Environment light (studio) against Monte Carlo of the same BRDF\n")
    print(markdown_table(report["environment"], [("feature", "feature", "s"), ("pixels", "pixels", "d"), ("p50", "p50", ".4f"),
                                                 ("p99", "p99", ".4f"), ("max", "max", ".4f")]))
    print("\n## White furnace (radiance 1 everywhere)\n")
    print(markdown_table(report["furnace"], [("material", "material", "s"), ("gpu_max", "GPU max", ".4f"),
                                             ("gpu_mean", "GPU mean", ".4f"), ("ref_max", "reference max", ".4f"),
                                             ("rel_p99", "p99 vs reference", ".4f"), ("rel_max", "max vs reference", ".4f")]))
    print(f"\n## Cost: a frame filled by one material (fenced medians of {3 * args.frames} interleaved rounds; AO, bloom, AA off;"
          " lighting / none: the median of the ratios paired round by round, and their interquartile range)\n")
    for row in cost:
        row["iqr"] = "{:.2f}-{:.2f}".format(*row["lighting_vs_none_iqr"])
    print(markdown_table(cost, [("feature", "feature", "s"), ("size", "size", "s"), ("bytes_per_pixel", "G-buffer B/px", "d"),
                                ("gbuffer_ms", "G-buffer ms", ".2f"), ("lighting_ms", "lighting ms", ".2f"),
                                ("lighting_vs_none", "lighting / none", ".2f"), ("iqr", "IQR", "s")]))
    if getattr(args, "json", None):
        from viewer.bench.common import write_json

        write_json(args.json, cost, **{k: v for k, v in report.items() if k != "cost"})
        progress(f"wrote {args.json}")
    if getattr(args, "plot", None):
        plot(report, maps, args.plot)
        progress(f"wrote {args.plot}")
    return 0


def plot(report: dict, maps: dict, path) -> None:
    with figure(path, 1, 3, figsize=(15, 4.2)) as (fig, (a, b, c)):
        im = a.imshow(np.minimum(maps["error"], 0.02), cmap="magma", vmin=0.0, vmax=0.02)
        for feature, (x, y) in maps["worst"].items():
            a.plot(x, y, "o", mfc="none", mec="cyan", ms=9)
            a.annotate(feature, (x, y), color="cyan", fontsize=7, xytext=(4, -4), textcoords="offset points")
        a.set_title("direct light, |GPU - ref| / ref (0-2 %)\ncircles: each row's worst pixel", fontsize=10)
        a.set_xticks([]), a.set_yticks([])
        fig.colorbar(im, ax=a, fraction=0.03)
        names = [r["feature"] for r in report["direct"]]
        xs = np.arange(len(names))
        b.bar(xs - 0.2, [r["p99"] for r in report["direct"]], 0.4, label="direct light p99")
        env = {r["feature"]: r["p99"] for r in report["environment"]}
        b.bar(xs + 0.2, [env.get(n, np.nan) for n in names], 0.4, label="environment p99 (vs Monte Carlo)")
        b.set_xticks(xs, names, rotation=30)
        b.set_ylabel("relative error")
        b.legend(fontsize=8)
        b.set_title("GPU against the float64 reference")
        big = [r for r in report["cost"] if r["size"] == report["cost"][0]["size"]]
        c.barh([r["feature"] for r in big], [r["lighting_ms"] for r in big], label="lighting")
        c.barh([r["feature"] for r in big], [r["gbuffer_ms"] for r in big], left=[r["lighting_ms"] for r in big], label="G-buffer")
        for k, r in enumerate(big):
            c.annotate(f"x{r['lighting_vs_none']:.2f}", (r["lighting_ms"], k), color="white", fontsize=8,
                       ha="right", va="center", xytext=(-3, 0), textcoords="offset points")
        c.set_xlabel(f"ms at {big[0]['size']}; x: lighting vs none")
        c.legend(fontsize=8)
        c.set_title("a frame filled by one material")
