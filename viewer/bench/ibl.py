"""`viewer bench ibl`: image-based lighting against its references, and what it costs.

- White furnace: a sphere in an environment of radiance 1 everywhere, as a uniform colour and as
  a map that goes through the whole prefilter; a white rough dielectric must return 1, a white
  metal 1 at every roughness (F0 = 1: all energy, no gain).
- Monte Carlo: pixels of a scene (DamagedHelmet where ../shared is, else demo:spheres) lit by the
  environment alone, against viewer/reference/ibl.py in float64 on the CPU; p99 relative error,
  beside the published split sum computed exactly (no map, no table): the method's own error.
- Cost: the prefilter once per environment, and screen_lighting with the map against the same
  frame with a uniform environment (fenced medians of one run).
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from viewer.bench.common import Rows, figure, markdown_table, median_of, progress, renderer_session, write_json
from viewer.render.gpu.export import decode_octahedral, srgb_to_linear
from viewer.render.settings import Settings, without_filters

GRAZING_N_DOT_V = 0.1
SHARED_HELMET = Path(__file__).resolve().parents[2].parent / "shared/assets/DamagedHelmet/glTF-Binary/DamagedHelmet.glb"


def environment_only(environment: str, **changes) -> Settings:
    """Settings with every filter off and only the environment lighting."""
    s = without_filters(**changes)
    s.lighting.environment = environment
    s.lighting.directional = False
    s.lighting.punctual = False
    return s


def sphere_scene(base_color, metallic: float, roughness: float):
    from viewer.scene import shapes
    from viewer.scene.demos import SceneBuilder
    from viewer.scene.model import Camera

    b = SceneBuilder("furnace")
    m = b.material("ball", base_color=(*base_color, 1.0), metallic=metallic, roughness=roughness)
    b.add(m, shapes.sphere(1.0, 96, 48))
    scene = b.build()
    scene.lights = []
    scene.ambient_color, scene.ambient_intensity = (1.0, 1.0, 1.0), 1.0
    scene.camera = Camera(position=(0.0, 0.0, 3.2), target=(0.0, 0.0, 0.0), fov_y=45.0, near=0.1, far=10.0)
    return scene


def constant_environment_file(folder: Path, value: float = 1.0, size=(64, 32)) -> Path:
    """A .hdr of one radiance everywhere (1.0 is exact in RGBE)."""
    from viewer.scene.environment import write_file

    return Path(write_file(folder / "furnace.hdr", np.full((size[1], size[0], 3), value, np.float32)))


def smooth_sky_file(folder: Path) -> Path:
    """A smooth sky: a blue gradient over a grey ground and a broad warm glow (no sharp edges),
    where the split sum's assumptions hold best."""
    from viewer.scene.environment import texel_directions, write_file

    d = texel_directions(128, 64)
    sky = 0.4 + 0.6 * np.clip(d[..., 1], 0, 1)[..., None] * np.array([0.6, 0.8, 1.0])
    sun = np.array([0.5, 0.6, -0.62]) / np.linalg.norm([0.5, 0.6, -0.62])
    glow = 2.0 * np.exp(-8 * (1 - d @ sun))[..., None] * np.array([1.0, 0.8, 0.6])
    return Path(write_file(folder / "smooth_sky.hdr", sky + glow))


def furnace_rows(renderer, map_path: Path) -> list[dict]:
    rows = Rows()
    for kind, env in (("uniform", "uniform"), ("map", str(map_path))):
        for label, base, metallic, rough in (("white dielectric", (1, 1, 1), 0.0, 1.0),
                                            ("white dielectric", (1, 1, 1), 0.0, 0.5),
                                            ("white metal", (1, 1, 1), 1.0, 0.0),
                                            ("white metal", (1, 1, 1), 1.0, 0.5),
                                            ("white metal", (1, 1, 1), 1.0, 1.0)):
            frame = renderer.render(sphere_scene(base, metallic, rough), None, environment_only(env))
            hdr = frame.target("hdr")[..., :3].astype(np.float64)
            covered = frame.target("vdepth") > 0
            values = hdr[covered]
            rows.append({"environment": kind, "material": label, "roughness": rough, "metallic": metallic,
                         "min": float(values.min()), "mean": float(values.mean()), "max": float(values.max()),
                         "worst": float(np.abs(values - 1.0).max())})
    return rows


def surface_samples(frame, count: int, seed: int = 0) -> dict:
    """`count` covered pixels of a frame and the surfaces the G-buffer holds there."""
    depth = frame.target("vdepth")
    ys, xs = np.nonzero(depth > 0)
    rng = np.random.default_rng(seed)
    pick = rng.choice(len(ys), size=min(count, len(ys)), replace=False)
    return surfaces_at(frame, ys[pick], xs[pick])


def surfaces_at(frame, ys, xs) -> dict:
    """The surfaces a frame's G-buffer holds at pixels (ys, xs), as the Monte Carlo reference takes them."""
    depth = frame.target("vdepth")
    albedo = frame.target("albedo")[ys, xs]
    material = frame.target("material")[ys, xs].astype(np.float64) / 65535.0
    rel = frame.camera.relative_positions(depth)[ys, xs]
    view = -rel / np.linalg.norm(rel, axis=1, keepdims=True)
    if frame.camera.orthographic:
        view = np.broadcast_to(-frame.camera.forward, rel.shape)
    return {"y": ys, "x": xs, "base": srgb_to_linear(albedo[:, :3]), "occlusion": albedo[:, 3] / 255.0,
            "metallic": material[:, 0], "roughness": material[:, 1], "normal": decode_octahedral(frame.target("normal")[ys, xs]),
            "view": view, "emissive": frame.target("emissive")[ys, xs, :3].astype(np.float64)}


def monte_carlo_error(renderer, scene, environment: str, pixels: int = 48, samples: int = 4096, seed: int = 0) -> dict:
    """Relative error of the environment light at `pixels` covered pixels against the CPU
    Monte Carlo reference (max over channels per pixel; p50, p99 and max over pixels)."""
    from viewer.reference.ibl import reflected_radiance
    from viewer.scene.environment import frame_environment

    settings = environment_only(environment, ssao__enabled=False)
    frame = renderer.render(scene, None, settings)
    s = surface_samples(frame, pixels, seed)
    gpu = frame.target("hdr")[s["y"], s["x"], :3].astype(np.float64) - s["emissive"]
    env = frame_environment(scene, settings)
    radiance = env.pixels.astype(np.float64) * settings.lighting.environment_intensity
    parts = {}
    ref = reflected_radiance(radiance, s["normal"], s["view"], s["base"], s["metallic"], s["roughness"], s["occlusion"],
                             settings.lighting.environment_rotation, samples=samples, seed=seed, parts=parts)
    # Silhouettes (n.v < 0.1: the normal-mapped normal almost or wholly turned from the eye) are
    # where the split sum is weakest and the view-dependent lobe degenerates; counted apart.
    facing = np.sum(s["normal"] * s["view"], axis=1) >= GRAZING_N_DOT_V

    def spread(value):
        per_pixel = (np.abs(value - ref) / np.maximum(np.abs(ref), 1e-3)).max(axis=1)
        return per_pixel, float(np.percentile(per_pixel[facing], 99)) if facing.any() else 0.0

    per_pixel, p99_facing = spread(gpu)
    split, split_facing = spread(parts["split_sum"])  # the published split sum computed exactly: the method's own error
    return {"pixels": int(len(per_pixel)), "p50": float(np.percentile(per_pixel, 50)), "p99": float(np.percentile(per_pixel, 99)),
            "max": float(per_pixel.max()), "facing_pixels": int(facing.sum()), "p99_facing": p99_facing,
            "split_sum_p99": float(np.percentile(split, 99)), "split_sum_p99_facing": split_facing,
            "mean_radiance": float(ref.mean())}


def cost_rows(renderer, scene, frames: int) -> list[dict]:
    """screen_lighting ms with the studio against a uniform environment, frames interleaved so
    that the shared machine's drift cancels (the first frame prefilters; later ones keep it)."""
    settings = {}
    for env in ("uniform", "studio"):
        settings[env] = Settings()
        settings[env].lighting.environment = env
        renderer.render(scene, None, settings[env])
    timed = {env: [] for env in settings}
    for _ in range(frames):
        for env, s in settings.items():
            timed[env].append(renderer.render(scene, None, s))
    base = median_of(timed["uniform"], ["screen_lighting"])
    return [{"environment": env, "screen_lighting_ms": median_of(f, ["screen_lighting"]), "frame_ms": median_of(f),
             "vs_uniform": median_of(f, ["screen_lighting"]) / base if base > 0 else float("nan")}
            for env, f in timed.items()]


def prefilter_ms(size, path: str, repeats: int = 3) -> float:
    """Median ms of uploading and prefiltering one environment (a fresh renderer each time)."""
    from viewer.scene import load_scene

    scene = load_scene("demo:cornell")
    times = []
    for _ in range(repeats):
        with renderer_session(size) as r:
            s = Settings()
            s.lighting.environment = path
            f = r.render(scene, None, s)
            times.append(f.stats.get("ibl_prefilter_ms", float("nan")))
    return float(np.median(times))


def main(args) -> int:
    from viewer.cli import parse_size
    from viewer.scene import load_scene

    size = parse_size(args.size)
    report = {}
    with tempfile.TemporaryDirectory() as tmp, renderer_session((256, 256)) as small:
        progress("white furnace ...")
        report["furnace"] = furnace_rows(small, constant_environment_file(Path(tmp)))
    print("## White furnace (radiance 1 everywhere; every sphere pixel should be 1)\n")
    print(markdown_table(report["furnace"], [("environment", "environment", "s"), ("material", "material", "s"),
                                             ("roughness", "roughness", ".2f"), ("min", "min", ".4f"),
                                             ("mean", "mean", ".4f"), ("max", "max", ".4f"), ("worst", "|x-1| max", ".4f")]))
    scenes = ([str(SHARED_HELMET)] if SHARED_HELMET.exists() else []) + ["demo:spheres?lights=0"]
    mc_rows = Rows()
    with tempfile.TemporaryDirectory() as tmp, renderer_session((320, 320)) as r:
        sky = str(smooth_sky_file(Path(tmp)))
        for spec in scenes:
            scene = load_scene(spec)
            for label, env in (("studio", "studio"), ("smooth sky", sky)):
                progress(f"Monte Carlo reference: {Path(spec).name} in {label} ...")
                mc_rows.append({"scene": Path(spec).name, "environment": label,
                                **monte_carlo_error(r, scene, env, pixels=96, samples=16384)})
    report["monte_carlo"] = mc_rows
    print("\n## Against a float64 Monte Carlo reference (environment light only, 320x320)\n")
    print(markdown_table(mc_rows, [("scene", "scene", "s"), ("environment", "environment", "s"), ("pixels", "pixels", "d"),
                                   ("p50", "p50 rel. error", ".4f"), ("p99", "p99 rel. error", ".4f"), ("max", "max", ".4f"),
                                   ("facing_pixels", "pixels n.v >= 0.1", "d"), ("p99_facing", "p99 there", ".4f"),
                                   ("split_sum_p99", "exact split sum p99", ".4f"),
                                   ("split_sum_p99_facing", "p99 there", ".4f")]))
    print("\nexact split sum: the published method with no map or table, the environment prefiltered exactly for the "
          "mirror direction (N = V = R) times the exact specular albedo, against the same reference")
    rows = Rows()
    with renderer_session(size) as r:
        for spec in (scenes[0], "demo:atrium"):
            progress(f"cost at {size[0]}x{size[1]}: {Path(spec).name} ...")
            rows += [{"scene": Path(spec).name, **row} for row in cost_rows(r, load_scene(spec), args.frames)]
    report["cost"] = rows
    prefilter = prefilter_ms((64, 64), "studio")
    report["prefilter_ms"] = prefilter
    print(f"\n## Cost at {size[0]}x{size[1]} (fenced medians of {args.frames} interleaved frames)\n")
    print(markdown_table(rows, [("scene", "scene", "s"), ("environment", "environment", "s"),
                                ("screen_lighting_ms", "screen lighting ms", ".2f"),
                                ("vs_uniform", "x uniform", ".3f"), ("frame_ms", "frame ms", ".1f")]))
    print(f"\nprefilter (upload, mips, GGX levels), once per environment: {prefilter:.1f} ms")
    if args.json:
        write_json(args.json, report)
    if args.plot:
        _plot(args.plot, report)
    return 0


def _plot(path, report) -> None:
    with figure(path, 1, 2, figsize=(11, 4.0)) as (fig, ax):
        rows = report["furnace"]
        labels = [f"{r['environment']} {r['material'].split()[1]} r{r['roughness']:.1f}" for r in rows]
        ax[0].bar(range(len(rows)), [r["worst"] for r in rows])
        ax[0].axhline(0.02, color="r", ls="--", label="2 % target")
        ax[0].set_xticks(range(len(rows)), labels, fontsize=7, rotation=40, ha="right")
        ax[0].set_ylabel("max |radiance - 1|")
        ax[0].set_title("white furnace")
        ax[0].legend()
        # Monte Carlo: the renderer's p99 beside the published split sum's, computed exactly.
        mc = report["monte_carlo"]
        x = np.arange(len(mc))
        ax[1].bar(x - 0.2, [r["p99"] for r in mc], 0.4, label="renderer")
        ax[1].bar(x + 0.2, [r["split_sum_p99"] for r in mc], 0.4, label="exact split sum")
        ax[1].axhline(0.05, color="r", ls="--", label="5 % target")
        ax[1].set_xticks(x, [f"{Path(r['scene']).stem.split('?')[0]}\n{r['environment']}" for r in mc], fontsize=7)
        ax[1].set_ylabel("p99 rel. error vs Monte Carlo")
        cost = ", ".join(f"{Path(c['scene']).stem.split(':')[-1]} x{c['vs_uniform']:.2f}"
                         for c in report["cost"] if c["environment"] == "studio")
        ax[1].set_title(f"environment light against Monte Carlo\nscreen lighting, studio / uniform: {cost}", fontsize=9)
        ax[1].legend(fontsize=7)
