"""`viewer bench converge`: what each still frame of refinement buys. Error against the number of
frames (1, 2, 4, ..., 64) and against their ms, for each sampled effect, against its reference:

- edges: the refined picture against the 8 x 8 supersampled image (rendered at 64x the pixels,
  box-filtered in linear light), edge RMSE as a ratio to no AA (`edge_rmse_ratio`); AA only, as
  `bench filters` compares it;
- environment light (files with a map): the mean of the N frames' HDR at 96 surface pixels
  against the float64 Monte Carlo reference of `bench ibl` (viewer/reference/ibl.py, 4096 GGX
  samples), p99 of the relative error (`p99_rel`). These frames keep the pixel centre
  (render.refine_subpixel = false) so that the row measures the lighting's convergence alone, not
  the pixel's area as well; the first frame is the split sum's;
- AO: the mean of the N frames' AO (the target lighting reads) against the ray-traced reference
  (256 rays a pixel), MAE as a ratio to AO = 1 (`mae_ratio`).

Rows are `{scene, effect, frames, ms, metric, value}`; ms is the wall time of the N frames,
fenced, from the first frame of the still image (shaders compiled before).
"""

from __future__ import annotations

from time import perf_counter

import numpy as np

from viewer.bench.common import Rows, figure, markdown_table, plain_log_axis, progress, report
from viewer.bench.filters import AA
from viewer.bench.references import edge_mask, supersampled
from viewer.render.settings import Settings, without_filters

COUNTS = (1, 2, 4, 8, 16, 32, 64)
SHARED_HELMET = "shared:DamagedHelmet/glTF-Binary/DamagedHelmet.glb"
COLUMNS = [("scene", "scene", ""), ("effect", "effect", ""), ("frames", "frames", "d"), ("ms", "ms", ".0f"),
           ("metric", "metric", ""), ("value", "value", ".4f")]


def refined_frames(renderer, scene, camera, settings, counts, on_frame):
    """Render max(counts) refinement frames of one still image; `on_frame(k, frame)` sees each, and
    yields (n, ms so far) at every n in counts."""
    s = settings.copy()
    s.render.refine_frames = max(counts)
    # Compile and upload outside the timing: a plain frame and two still frames of a view beside
    # this one (the first still frame and the later ones are different programs).
    warm = camera or scene.default_camera(renderer.size[0] / renderer.size[1])
    warm = warm.translated((1e-3, 0.0, 0.0))
    renderer.render(scene, warm, s)
    for _ in range(2):
        renderer.render(scene, warm, s, refine=True)
    renderer.render(scene, camera, s)
    renderer.ctx.finish()
    elapsed = 0.0
    for k in range(max(counts)):
        t0 = perf_counter()
        frame = renderer.render(scene, camera, s, refine=True)
        renderer.ctx.finish()
        elapsed += (perf_counter() - t0) * 1e3
        on_frame(k, frame)
        if k + 1 in counts:
            yield k + 1, elapsed


def edge_rows(make, name, scene, camera, size, counts) -> list[dict]:
    progress(f"{name}: 8 x 8 supersampled reference ({size[0] * 8}x{size[1] * 8}) ...")
    base = without_filters(keep=AA)
    ref = supersampled(make, scene, camera, base, size, 8, 8)
    r = make(size)
    edges = edge_mask(r.render(scene, camera, without_filters(render__view="albedo")))

    def rms(image):
        d = np.abs(image / 255.0 - ref).mean(axis=-1)[edges]
        return float(np.sqrt(np.mean(d * d)))

    none = rms(r.render(scene, camera, without_filters(keep=AA, aa__mode="none")).image())
    images = {}
    rows = Rows()
    for n, ms in refined_frames(r, scene, camera, base, counts, lambda k, f: images.__setitem__("last", f.image())):
        rows.append({"scene": name, "effect": "edges", "frames": n, "ms": ms, "metric": "edge_rmse_ratio",
                     "value": rms(images["last"]) / none})
    return rows


def interior_pixels(frame, count: int, seed: int = 0):
    """`count` covered pixels whose 3 x 3 neighbourhood is covered too (not the silhouette's)."""
    from scipy import ndimage

    inside = ndimage.binary_erosion(frame.target("vdepth") > 0, iterations=1)
    ys, xs = np.nonzero(inside)
    pick = np.random.default_rng(seed).choice(len(ys), size=min(count, len(ys)), replace=False)
    return ys[pick], xs[pick]


def environment_rows(r, name, scene, counts, pixels: int = 96, samples: int = 16384) -> list[dict]:
    from viewer.bench.ibl import environment_only, surfaces_at
    from viewer.reference.ibl import reflected_radiance
    from viewer.scene.environment import frame_environment

    s = environment_only("studio", ssao__enabled=False, render__refine_subpixel=False)
    env = frame_environment(scene, s)
    radiance = env.pixels.astype(np.float64) * s.lighting.environment_intensity
    first = r.render(scene, None, s)
    ys, xs = interior_pixels(first, pixels)
    p = surfaces_at(first, ys, xs)
    truth = reflected_radiance(radiance, p["normal"], p["view"], p["base"], p["metallic"], p["roughness"],
                               p["occlusion"], s.lighting.environment_rotation, samples=samples)
    gpu = []
    timings = dict(refined_frames(r, scene, None, s, counts,
                                  lambda k, f: gpu.append(f.target("hdr")[ys, xs, :3].astype(np.float64) - p["emissive"])))
    rows = Rows()
    for n in counts:
        mean = np.mean(gpu[:n], axis=0)
        rel = (np.abs(mean - truth) / np.maximum(np.abs(truth), 1e-3)).max(axis=1)
        rows.append({"scene": name, "effect": "environment", "frames": n, "ms": timings[n], "metric": "p99_rel",
                     "value": float(np.percentile(rel, 99))})
    return rows


def ao_rows(r, name, scene, camera, size, counts, ref_samples: int = 256) -> list[dict]:
    from viewer.bench.ao import ao_errors, upsample_nearest
    from viewer.reference.ao import reference_ao
    from viewer.render.lighting.ao_params import ssao_radius

    s = Settings()
    radius = ssao_radius(scene, s)
    progress(f"{name}: ray-traced AO reference ({ref_samples} rays a pixel) ...")
    ref = reference_ao(scene, camera, size, radius, ref_samples).ao
    plan = r.plan(scene, s)
    ao_target = plan.resolve("ao")
    sums = {}

    def on_frame(k, frame):
        ao = frame.target(ao_target).astype(np.float64)
        if ao.shape != ref.shape:  # half resolution AO: each pixel takes its AO texel
            ao = upsample_nearest(ao, ref.shape)
        sums["ao"] = ao if k == 0 else sums["ao"] + ao
        sums["n"] = k + 1
        sums.setdefault("covered", frame.target("vdepth") > 0)

    rows = Rows()
    for n, ms in refined_frames(r, scene, camera, s, counts, on_frame):
        err = ao_errors(sums["ao"] / sums["n"], ref, sums["covered"])
        rows.append({"scene": name, "effect": "ao", "frames": n, "ms": ms, "metric": "mae_ratio", "value": err["ratio"]})
    return rows


def run(specs, size, counts=COUNTS) -> list[dict]:
    from viewer.bench.common import Session
    from viewer.render.gpu.context import create_headless_context, release_context
    from viewer.scene import load_scene
    from viewer.scene.environment import frame_environment

    rows = Rows()
    ctx = create_headless_context()
    session = Session(ctx, timing="fence")
    make = session.renderer
    try:
        for spec in specs:
            scene = load_scene(spec)
            name = scene.name
            camera = scene.default_camera(size[0] / size[1])
            rows += edge_rows(make, name, scene, camera, size, counts)
            session.release()  # the 8 x 8 renderer's targets are large
            if not frame_environment(scene, Settings()).uniform:
                progress(f"{name}: environment light against Monte Carlo ...")
                rows += environment_rows(make(size), name, scene, counts)
            rows += ao_rows(make(size), name, scene, camera, size, counts)
            session.release()
    finally:
        session.release()
        release_context(ctx)
    return rows


def main(args) -> int:
    from viewer.bench.plan import resolve
    from viewer.cli import parse_size

    specs = [s for s in (resolve(spec) for spec in (args.scenes or ["demo:atrium", SHARED_HELMET])) if s is not None]
    rows = run(specs, parse_size(args.size))
    return report(rows, markdown_table(rows, COLUMNS), plot, args)


def plot(rows, path) -> None:
    with figure(path, 1, 2, figsize=(11, 4.2)) as (fig, ax):
        keys = sorted({(r["scene"], r["effect"]) for r in rows})
        for scene, effect in keys:
            rs = [r for r in rows if r["scene"] == scene and r["effect"] == effect]
            label = f"{scene}: {effect} ({rs[0]['metric']})"
            ax[0].plot([r["frames"] for r in rs], [r["value"] for r in rs], "o-", label=label)
            ax[1].plot([r["ms"] for r in rs], [r["value"] for r in rs], "o-", label=label)
        for a, xlabel in ((ax[0], "still frames"), (ax[1], "ms of those frames")):
            plain_log_axis(a, "x")
            plain_log_axis(a, "y")
            a.set_xlabel(xlabel)
            a.grid(True, which="both", alpha=0.3)
        ax[0].set_ylabel("error (metric per effect; lower is better)")
        ax[0].legend(fontsize=7)
        ax[0].set_title("still-frame refinement: error against frames")
        ax[1].set_title("and against time")
