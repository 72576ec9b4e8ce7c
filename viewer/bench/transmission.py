"""`viewer bench transmission`: light through surfaces against a float64 ray tracer, and what the
copy of the opaque frame and the transmissive pass cost.

- Error: a glass sphere and a tilted glass slab in front of an emitting textured backdrop (no
  lights, a black environment: the glass shows only what it lets through), thin-walled and with
  a volume, smooth and rough, clear and attenuated, against viewer/reference/transmission.py
  (Embree through trimesh, Snell refraction through the real geometry). |GPU - reference| /
  max(reference, 0.05) at sampled interior pixels of the glass, p50 and p99. A sphere at the
  frame's edge shows what screen-space refraction cannot see: what is off screen.
- Cost: ms of transmission_source (the copy and its mip chain, the mips apart) and of the
  transparent pass at 1280x720 and 320x180, fenced medians.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from viewer.bench.common import Rows, figure, markdown_table, median_of, progress, renderer_session, timed_frames
from viewer.render.settings import without_filters

ERROR_FLOOR = 0.05
BACKDROP = dict(corner=(-5.0, -3.5, -2.5), edge_u=(10.0, 0.0, 0.0), edge_v=(0.0, 7.0, 0.0))
ROUGHNESS = (0.0, 0.1, 0.25, 0.5)


def backdrop_texture(size: int = 256) -> np.ndarray:
    """A smooth colour pattern (sRGB, row 0 = top): low enough in frequency that the backdrop's
    own filtering on screen changes it little, so that the error measured is the refraction's."""
    s, t = np.meshgrid((np.arange(size) + 0.5) / size, 1.0 - (np.arange(size) + 0.5) / size)
    r = 0.5 + 0.4 * np.sin(2 * np.pi * 3 * s) * np.cos(2 * np.pi * 2 * t)
    g = 0.5 + 0.4 * np.cos(2 * np.pi * 4 * s + 1.0)
    b = 0.5 + 0.4 * np.sin(2 * np.pi * 3 * t + 0.5)
    rgb = np.clip(np.stack([r, g, b], -1), 0, 1)
    return np.dstack([np.round(rgb * 255).astype(np.uint8), np.full((size, size), 255, np.uint8)])


def case_scene(shape: str, roughness: float, volume: bool, attenuated: bool = False, at_edge: bool = False):
    """The GPU's scene and the reference's (Glass, Backdrop) for one case."""
    from viewer.reference.transmission import Backdrop, Glass
    from viewer.scene import material_features as mf
    from viewer.scene import shapes
    from viewer.scene.demos import SceneBuilder
    from viewer.scene.model import Camera, Texture

    texture = backdrop_texture()
    b = SceneBuilder("transmission")
    wall = b.material("backdrop", base_color=(0.0, 0.0, 0.0, 1.0), metallic=0.0, roughness=1.0, emissive=(1.0, 1.0, 1.0),
                      emissive_texture=Texture("backdrop", texture))
    qp, qn, quv, qf = shapes.quad(BACKDROP["corner"], BACKDROP["edge_u"], BACKDROP["edge_v"], 1.0, (1, 1))
    b.add(wall, (qp, qn, quv / [np.linalg.norm(BACKDROP["edge_u"]), np.linalg.norm(BACKDROP["edge_v"])], qf))  # (s, t)
    absorption_colour = (0.3, 0.6, 0.9)
    thickness = 2.0 if shape == "sphere" else 0.5
    vol = mf.Volume(thickness=thickness, attenuation_distance=1.5 if attenuated else float("inf"),
                    attenuation_color=absorption_colour if attenuated else (1.0, 1.0, 1.0)) if volume else None
    glass = b.material("glass", base_color=(1.0, 1.0, 1.0, 1.0), metallic=0.0, roughness=roughness,
                       transmission=mf.Transmission(1.0), volume=vol)
    offset = np.array([2.05, 0.0, 0.0]) if at_edge else np.zeros(3)
    if shape == "sphere":
        part = shapes.sphere(1.0, 96, 48)
        matrix = np.eye(4)
    else:
        part = shapes.box((2.2, 2.2, 0.5))
        c, s = np.cos(np.radians(35)), np.sin(np.radians(35))
        matrix = np.array([[c, 0, s, 0], [0, 1, 0, 0], [-s, 0, c, 0], [0, 0, 0, 1.0]])
    matrix = matrix.copy()
    matrix[:3, 3] = offset
    b.add(glass, part, matrix)
    scene = b.build()
    scene.lights = []
    scene.ambient_color, scene.ambient_intensity = (0.0, 0.0, 0.0), 0.0
    scene.camera = Camera(position=(0.0, 0.0, 4.0), target=(0.0, 0.0, 0.0), fov_y=45.0, near=0.1, far=20.0)
    p, _, _, f = shapes.place(part, matrix)
    import trimesh

    mesh = trimesh.Trimesh(p, f, process=True)  # welded: one closed surface, smooth normals across the seams
    sigma = vol.absorption() if vol is not None else (0.0, 0.0, 0.0)
    ref_glass = Glass(mesh, ior=1.5, roughness=roughness, thin=not volume, absorption=sigma, flat=shape != "sphere")
    backdrop = Backdrop(*(np.asarray(BACKDROP[k], np.float64) for k in ("corner", "edge_u", "edge_v")), texture)
    return scene, ref_glass, backdrop


CASES = [(f"{shape}, {'volume' if volume else 'thin'}", shape, volume, False, False)
         for shape in ("sphere", "slab") for volume in (False, True)]
CASES += [("sphere, volume, attenuated", "sphere", True, True, False), ("slab, volume, attenuated", "slab", True, True, False),
          ("sphere, volume, at the frame's edge", "sphere", True, False, True)]


def error_rows(renderer, pixels: int = 300, samples: int = 48, only: dict | None = None) -> list[dict]:
    """One row per (case, roughness); `only` maps case labels to the roughness values to run
    (default: every case at every roughness of ROUGHNESS)."""
    from scipy.ndimage import binary_erosion

    from viewer.reference.raycast import camera_ray_bundle
    from viewer.reference.transmission import transmitted_radiance

    rows = []
    w, h = renderer.size
    settings = without_filters(lighting__environment="uniform")
    for label, shape, volume, attenuated, at_edge in CASES:
        if only is not None and label not in only:
            continue
        for rough in (only or {}).get(label, ROUGHNESS if not (attenuated or at_edge) else (0.0,)):
            scene, glass, backdrop = case_scene(shape, rough, volume, attenuated, at_edge)
            hdr = renderer.render(scene, None, settings).target("hdr")[..., :3].astype(np.float64)
            origins, dirs = camera_ray_bundle(scene.camera, (w, h))
            hit, _ = transmitted_radiance(glass, backdrop, origins.reshape(-1, 3), dirs.reshape(-1, 3), samples=1)
            inner = binary_erosion(hit.reshape(h, w), iterations=2)
            ys, xs = np.nonzero(inner)
            pick = np.random.default_rng(0).choice(len(ys), size=min(pixels, len(ys)), replace=False)
            idx = ys[pick] * w + xs[pick]
            _, ref = transmitted_radiance(glass, backdrop, origins.reshape(-1, 3)[idx], dirs.reshape(-1, 3)[idx],
                                          samples=samples)
            gpu = hdr[ys[pick], xs[pick]]
            rel = np.abs(gpu - ref).max(axis=1) / np.maximum(ref.max(axis=1), ERROR_FLOOR)
            rows.append({"case": label, "roughness": rough, "pixels": int(len(pick)), "p50": float(np.median(rel)),
                         "p99": float(np.percentile(rel, 99)), "mean_ref": float(ref.mean()), "mean_gpu": float(gpu.mean())})
            progress(f"  {label}, roughness {rough}: p50 {rows[-1]['p50']:.3f} p99 {rows[-1]['p99']:.3f}")
    return rows


def cost_rows(renderer, frames: int) -> list[dict]:
    s = without_filters(lighting__environment="uniform")
    s.profile.fence = True
    rows = []
    for label, volume in (("thin", False), ("volume", True)):
        scene, _, _ = case_scene("sphere", 0.25, volume)
        timed = timed_frames(renderer, scene, None, s, frames)
        rows.append({"case": f"sphere, {label}, roughness 0.25", "size": f"{renderer.size[0]}x{renderer.size[1]}",
                     "copy_and_mips_ms": median_of(timed, ("transmission_source",)),
                     "mips_ms": float(np.median([f.stats.get("transmission_mips_ms", np.nan) for f in timed])),
                     "transparent_ms": median_of(timed, ("transparent",)), "frame_ms": median_of(timed),
                     "copy_mib": timed[-1].plan.targets["transmission_source"].bytes_at(renderer.size) / 2 ** 20})
    return rows


def main(args) -> int:
    from viewer.cli import parse_size

    size = parse_size(args.size)
    small = (320, 180)
    with renderer_session(small) as r:
        progress("error against the float64 ray tracer at 320x180 ...")
        errors = error_rows(r)
    cost = Rows()
    for s in (size, small):
        with renderer_session(s) as r:
            progress(f"cost at {s[0]}x{s[1]} ...")
            cost += cost_rows(r, args.frames)
    print("## Transmission against the float64 ray tracer (320x180; |GPU - ref| / max(ref, 0.05) at sampled interior pixels)\n")
    print(markdown_table(errors, [("case", "case", "s"), ("roughness", "roughness", ".2f"), ("pixels", "pixels", "d"),
                                  ("p50", "p50", ".3f"), ("p99", "p99", ".3f"), ("mean_ref", "mean ref", ".3f"),
                                  ("mean_gpu", "mean GPU", ".3f")]))
    print(f"\n## Cost (fenced medians of {args.frames} frames)\n")
    print(markdown_table(cost, [("case", "case", "s"), ("size", "size", "s"), ("copy_and_mips_ms", "copy + mips ms", ".2f"),
                                ("mips_ms", "of which mips", ".2f"), ("transparent_ms", "transmissive pass ms", ".2f"),
                                ("frame_ms", "frame ms", ".2f"), ("copy_mib", "copy MiB", ".2f")]))
    if getattr(args, "json", None):
        from viewer.bench.common import write_json

        write_json(args.json, cost, errors=errors)
        progress(f"wrote {args.json}")
    if getattr(args, "plot", None):
        plot(errors, cost, args.plot)
        progress(f"wrote {args.plot}")
    return 0


def plot(errors: list[dict], cost: list[dict], path) -> None:
    with figure(path, 1, 2, figsize=(12, 4.2)) as (fig, (a, b)):
        for label in dict.fromkeys(r["case"] for r in errors):
            rows = [r for r in errors if r["case"] == label]
            x = [r["roughness"] for r in rows]
            line = a.plot(x, [r["p50"] for r in rows], "o-" if len(rows) > 1 else "s", label=label)[0]
            a.plot(x, [r["p99"] for r in rows], "--" if len(rows) > 1 else "x", color=line.get_color(), alpha=0.45)
        a.set_xlabel("roughness")
        a.set_ylabel("|GPU - ref| / ref: p50 (solid), p99 (dashed)")
        a.set_yscale("log")
        a.legend(fontsize=7)
        a.set_title("against the float64 ray tracer, 320x180")
        names = [f"{r['case'].split(',')[1].strip()} {r['size']}" for r in cost]
        b.barh(names, [r["copy_and_mips_ms"] for r in cost], label="copy + mips")
        b.barh(names, [r["transparent_ms"] for r in cost], left=[r["copy_and_mips_ms"] for r in cost], label="transmissive pass")
        b.set_xlabel("ms")
        b.legend(fontsize=8)
        b.set_title("cost")


# ---- files for the Khronos Sample Viewer (viewer/bench/sample_viewer.py, tests/test_sample_viewer.py) ----

SAMPLE_VIEWER_CASES = {
    "thin": ({"KHR_materials_transmission": {"transmissionFactor": 1.0}}, 0.0),
    "volume": ({"KHR_materials_transmission": {"transmissionFactor": 1.0}, "KHR_materials_volume": {"thicknessFactor": 2.0}}, 0.0),
    "attenuated": ({"KHR_materials_transmission": {"transmissionFactor": 1.0},
                    "KHR_materials_volume": {"thicknessFactor": 2.0, "attenuationDistance": 1.5,
                                             "attenuationColor": [0.3, 0.6, 0.9]}}, 0.0),
    "rough": ({"KHR_materials_transmission": {"transmissionFactor": 1.0}}, 0.3),
}


def sample_viewer_file(case: str, path) -> None:
    """A glTF file of the error scene (a glass sphere before the emitting backdrop), with the
    camera of the bench as its camera 0 (the Sample Viewer's --camera 0)."""
    import json

    from viewer.scene import shapes
    from viewer.scene.gltf_builder import GltfBuilder

    extensions, roughness = SAMPLE_VIEWER_CASES[case]
    b = GltfBuilder()
    glass = b.material(pbrMetallicRoughness={"baseColorFactor": [1, 1, 1, 1], "metallicFactor": 0.0, "roughnessFactor": roughness},
                       extensions=extensions)
    b.shape(shapes.sphere(1.0, 64, 32), glass)
    qp, qn, quv, qf = shapes.quad(BACKDROP["corner"], BACKDROP["edge_u"], BACKDROP["edge_v"], 1.0, (1, 1))
    quv = quv / [np.linalg.norm(BACKDROP["edge_u"]), np.linalg.norm(BACKDROP["edge_v"])]
    wall = b.material(pbrMetallicRoughness={"baseColorFactor": [0, 0, 0, 1], "metallicFactor": 0.0, "roughnessFactor": 1.0},
                      emissiveFactor=[1, 1, 1], emissiveTexture={"index": b.texture(backdrop_texture())})
    b.shape((qp, qn, quv, qf), wall)
    tree = b.tree()
    tree["extensionsUsed"] = sorted(extensions)
    tree["cameras"] = [{"type": "perspective", "perspective": {"yfov": float(np.radians(45.0)), "znear": 0.1, "zfar": 100.0,
                                                                 "aspectRatio": 4.0 / 3.0}}]
    tree["nodes"].append({"camera": 0, "translation": [0.0, 0.0, 4.0]})
    tree["scenes"][0]["nodes"].append(len(tree["nodes"]) - 1)
    Path(path).write_text(json.dumps(tree))
