"""`viewer bench ao`: screen-space AO against the ray-traced reference, error against ms.

For each scene, method (hemisphere, gtao), sample count and blur on/off: the AO passes' ms
(median of fenced frames) and the error of the AO that lighting uses against the reference,
on pixels both cover: MAE, RMSE, p95 of |error|, bias (mean signed error), and the MAE of the
trivial answer AO = 1 on the same pixels.
"""

from __future__ import annotations

import numpy as np

from viewer.bench.common import Rows, figure, markdown_table, median_ms, pareto, plain_log_axis, progress, renderer_session, report
from viewer.bench.views import ao_views
from viewer.render.gpu.export import upsample_nearest

METHODS = ("hemisphere", "gtao")
SAMPLES = (4, 8, 16, 32, 64)
COLUMNS = [("scene", "scene", ""), ("view", "view", ""), ("method", "method", ""), ("samples", "samples", "d"), ("blur", "blur", ""),
           ("ms", "ms", ".2f"), ("mae", "MAE", ".4f"), ("rmse", "RMSE", ".4f"), ("p95", "p95", ".3f"),
           ("bias", "bias", "+.4f"), ("ratio", "MAE / trivial", ".2f"), ("bake_s", "bake s (load)", ".1f"),
           ("pareto", "Pareto", "")]


def ao_errors(ao: np.ndarray, ref: np.ndarray, covered: np.ndarray) -> dict:
    m = covered & np.isfinite(ref) & np.isfinite(ao)
    e = ao[m].astype(np.float64) - ref[m]
    trivial = float(np.mean(1.0 - ref[m])) if m.any() else 0.0
    mae = float(np.mean(np.abs(e))) if m.any() else 0.0
    return {"mae": mae, "rmse": float(np.sqrt(np.mean(e * e))) if m.any() else 0.0,
            "p95": float(np.percentile(np.abs(e), 95)) if m.any() else 0.0, "bias": float(np.mean(e)) if m.any() else 0.0,
            "trivial_mae": trivial, "ratio": mae / trivial if trivial > 0 else float("inf"), "pixels": int(m.sum())}


AO_PASSES = ("ssao", "ssao_blur", "ao_upsample")  # what the ms column times


def ssao_frame(renderer, scene, camera, settings, frames: int, passes=AO_PASSES):
    """Median ms of the AO passes, and the AO that lighting used (row 0 = top)."""
    from viewer.render.graph.pipeline import plan
    from viewer.render.graph.views import view_showing

    s = settings.copy()
    ao_target = plan(scene, s, renderer.size, software=renderer.software).resolve("ao")  # the AO lighting uses
    s.render.view = view_showing(ao_target)
    ms, frame = median_ms(renderer, scene, camera, s, passes, frames)
    ao = frame.target(ao_target).astype(np.float32)
    covered = frame.target("vdepth") > 0
    return ms, ao, covered


def run(scene_specs, size=(1280, 720), methods=METHODS, samples=SAMPLES, blurs=(False, True), frames: int = 5,
        ref_samples: int = 256, resolutions=("full",), log=progress, baked: bool = True) -> list[dict]:
    """`baked`: also the row of ssao.baked for every still scene (which bakes it, seconds each)."""
    from viewer.reference.ao import reference_ao
    from viewer.render.lighting.ao_params import ssao_radius
    from viewer.render.settings import Settings
    from viewer.scene import load_scene

    rows = Rows()
    with renderer_session(size) as renderer:
        for spec in scene_specs:
            scene = load_scene(spec)
            for view, camera, inside in ao_views(scene, size[0] / size[1]):
                rows += _view_rows(renderer, scene, view, camera, inside, size, methods, samples, blurs, frames, baked,
                                   ref_samples, resolutions, log)
    return rows


def _view_rows(renderer, scene, view, camera, inside, size, methods, samples, blurs, frames, baked, ref_samples,
               resolutions, log) -> list[dict]:
    from viewer.reference.ao import reference_ao
    from viewer.render.lighting.ao_params import ssao_radius
    from viewer.render.settings import Settings

    radius = ssao_radius(scene, Settings())
    ref = reference_ao(scene, camera, size, radius, ref_samples)
    log(f"{scene.name} ({view}): R = {radius:.4g}, reference {ref_samples} rays/px "
        f"({'cached' if ref.cached else f'{ref.seconds:.1f} s'})")
    rows = Rows()
    for res in resolutions:
        for method in methods:
            for n in samples:
                for blur in blurs:
                    s = Settings()
                    s.ssao.method, s.ssao.samples, s.ssao.blur, s.ssao.resolution = method, int(n), bool(blur), res
                    s.ssao.guard_band = 0.0  # the first layer on screen only; the guard band has rows of its own
                    ms, ao, covered = ssao_frame(renderer, scene, camera, s, frames)
                    if ao.shape != ref.ao.shape:  # half resolution: compare at the frame's pixels
                        ao = upsample_nearest(ao, ref.ao.shape)
                    rows.append({"scene": scene.name, "view": view, "interior": inside,
                                 "method": method if res == "full" else f"{method} (half res)",
                                 "samples": int(n), "blur": bool(blur), "ms": ms, "radius": radius,
                                 "size": f"{size[0]}x{size[1]}", "resolution": res, **ao_errors(ao, ref.ao, covered)})
    rows += second_layer_rows(renderer, scene, view, camera, inside, size, radius, ref, samples, frames)
    if baked:
        rows += baked_rows(renderer, scene, view, camera, inside, size, radius, ref, frames, log)
    for row, front in zip(rows, pareto([(r["ms"], r["mae"]) for r in rows])):
        row["pareto"] = "yes" if front else ""
        row.setdefault("bake_s", float("nan"))  # screen-space methods: nothing at load
    return rows


# Methods that see more than the first depth layer on screen: (label, ssao settings, extra passes).
BEYOND_SCREEN = (("gtao, 2 layers", {"layers": 2}, ("second_layer",)),
                 ("gtao, guard band 15%", {"guard_band": 0.15}, ("ao_guard",)),
                 ("gtao, guard band + 2 layers", {"guard_band": 0.15, "layers": 2}, ("ao_guard", "second_layer")))


def second_layer_rows(renderer, scene, view, camera, inside, size, radius, ref, samples, frames) -> list[dict]:
    """GTAO (blur, full resolution) with a second depth layer (ssao.layers = 2), a guard band
    (ssao.guard_band), or both; ms includes their extra depth passes."""
    from viewer.render.settings import Settings

    rows = []
    for label, changes, passes in BEYOND_SCREEN:
        for n in samples:
            s = Settings()
            s.ssao.method, s.ssao.samples, s.ssao.blur, s.ssao.resolution = "gtao", int(n), True, "full"
            s.ssao.guard_band = 0.0
            for key, value in changes.items():
                setattr(s.ssao, key, value)
            ms, ao, covered = ssao_frame(renderer, scene, camera, s, frames, passes=passes + AO_PASSES)
            rows.append({"scene": scene.name, "view": view, "interior": inside, "method": label, "samples": int(n),
                         "blur": True, "ms": ms, "radius": radius, "size": f"{size[0]}x{size[1]}", "resolution": "full",
                         **ao_errors(ao, ref.ao, covered)})
    return rows


_BAKED: dict = {}  # (id(scene), R) -> the BakedAO timed in this run


def baked_rows(renderer, scene, view, camera, inside, size, radius, ref, frames, log) -> list[dict]:
    """ssao.baked: AO ray-traced into a lightmap at load. ms is the frame's baked_ao pass; the bake
    itself (load time, once per scene: timed here afresh) is in bake_s."""
    from viewer.scene.baked_ao import SAMPLES
    from viewer.render.settings import Settings
    from viewer.scene.baked_ao import bake, bakeable

    if not bakeable(scene):
        return []
    baked = _BAKED.get((id(scene), radius))
    if baked is None:  # timed afresh once per scene and bench run (the cache is written for the renderer)
        texels = Settings().ssao.baked_texels
        baked = _BAKED[(id(scene), radius)] = bake(scene, radius, SAMPLES, refresh=True, texels_per_radius=texels)
        log(f"{scene.name}: baked {baked.triangles} triangles, {baked.texels} texels x {SAMPLES} rays in {baked.seconds:.1f} s")
    s = Settings()
    s.ssao.baked = True
    ms, ao, covered = ssao_frame(renderer, scene, camera, s, frames, passes=("baked_ao",))
    return [{"scene": scene.name, "view": view, "interior": inside, "method": "baked lightmap", "samples": SAMPLES,
             "blur": False, "ms": ms, "radius": radius, "size": f"{size[0]}x{size[1]}", "resolution": "lightmap",
             "bake_s": baked.seconds, "bake_s_per_mtri": baked.seconds / max(baked.triangles, 1) * 1e6,
             "texels": baked.texels, **ao_errors(ao, ref.ao, covered)}]


def interior_summary(rows: list[dict]) -> str:
    """Per view, GTAO (16 samples, blur) with and without what sees beyond the first layer on screen
    (the default is the 15 % guard band), and the baked lightmap (ssao.baked): MAE, bias and the
    ratio to AO = 1."""
    picked = [r for r in rows if (r["method"].startswith("gtao") and "half res" not in r["method"]
                                  and r["samples"] == 16 and r["blur"]) or r["method"] == "baked lightmap"]
    return markdown_table(picked, [("scene", "scene", ""), ("view", "view", ""), ("interior", "interior", ""),
                                   ("method", "method", ""), ("mae", "MAE", ".4f"), ("bias", "bias", "+.4f"),
                                   ("trivial_mae", "MAE of AO = 1", ".4f"), ("ratio", "ratio to AO = 1", ".2f")])


def table(rows: list[dict]) -> str:
    return markdown_table(rows, COLUMNS)


def plot(rows: list[dict], path) -> None:
    scenes = list(dict.fromkeys((r["scene"], r.get("view", "default")) for r in rows))
    with figure(path, 1, len(scenes), figsize=(5.5 * len(scenes), 4.2), squeeze=False) as (fig, axes):
        markers = {"hemisphere": "o", "gtao": "s", "hemisphere (half res)": "v", "gtao (half res)": "D", "gtao, 2 layers": "P",
                   "gtao, guard band 15%": "X", "gtao, guard band + 2 layers": "h", "baked lightmap": "*"}
        for ax, scene in zip(axes[0], scenes):
            rs = [r for r in rows if (r["scene"], r.get("view", "default")) == scene]
            for method in dict.fromkeys(r["method"] for r in rs):
                for blur, fill in ((False, "none"), (True, None)):
                    pts = sorted((r["ms"], r["mae"], r["samples"]) for r in rs if r["method"] == method and r["blur"] == blur)
                    if not pts:
                        continue
                    xs, ys, ns = zip(*pts)
                    line = ax.plot(xs, ys, marker=markers.get(method, "o"), linestyle="-" if blur else ":",
                                   label=f"{method}{' + blur' if blur else ''}", mfc=fill)[0]
                    for x, y, n in pts:
                        ax.annotate(str(n), (x, y), textcoords="offset points", xytext=(3, 3), fontsize=7, color=line.get_color())
            front = sorted((r["ms"], r["mae"]) for r in rs if r["pareto"])
            ax.plot(*zip(*front), color="black", linewidth=2.5, alpha=0.25, label="Pareto front")
            ax.axhline(rs[0]["trivial_mae"], color="grey", linestyle="--", linewidth=1, label="AO = 1 (trivial)")
            plain_log_axis(ax, "x")
            ax.set_xlabel("AO passes, ms (median, fenced)")
            ax.set_ylabel("MAE against ray-traced AO")
            ax.set_title(f"{scene[0]} {scene[1]} ({rs[0]['size']})")
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=7)


def main(args) -> int:
    from viewer.cli import parse_size

    size = parse_size(args.size)
    samples = tuple(int(v) for v in args.samples.split(",")) if args.samples else SAMPLES
    rows = run(args.scenes or ["demo:atrium", "demo:cornell", "demo:interior"], size, samples=samples, frames=args.frames,
               ref_samples=args.ref_samples, resolutions=tuple(args.resolutions.split(",")))
    return report(rows, table(rows) + "\n\n### Per view, GTAO 16 + blur at full resolution (the default adds the 15 % guard band, and runs at half "
                  "resolution on software GL) and the baked lightmap\n\n"
                  + interior_summary(rows), plot, args)
