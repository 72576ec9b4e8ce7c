"""`viewer bench filters`: what each filter on the finished image costs and how close it gets.

- AA (none, fxaa, mask, SSAA 2x = two samples per pixel on a 2 x 1 grid) against the image
  rendered at 4x the pixel count (2 x 2) and box-filtered in linear light.
- While the view moves: temporal AA at render scale 1 and 0.5 beside no AA, FXAA and SMAA over a
  scripted orbit, each frame against its pose's 8 x 8 image (viewer/bench/temporal.py).
- Motion blur at several sample counts against 32 sub-frames averaged over the shutter (the
  camera slides sideways while the shutter is open), in linear HDR, shown through the same
  display transform.
- Bloom against a float64 CPU run of the same chain (viewer/reference/bloom.py).
Errors are on display values in [0, 1]: MAE and PSNR on all covered pixels and on edge pixels
(depth or normal discontinuities of the G-buffer, grown by one pixel).
"""

from __future__ import annotations

import numpy as np

from viewer.bench.common import Rows, Session, figure, markdown_table, median_ms, median_of, progress, report, timed_frames
from viewer.bench.references import BEFORE_AA, box_downsample, edge_mask, shutter_average, supersampled
from viewer.reference.tonemap import display
from viewer.render.settings import without_filters

# The AA rows keep only AA: AO and glow change with resolution, which would blur the comparison
# of AA against a supersampled reference.
AA = ("aa",)

COLUMNS = [("filter", "filter", ""), ("mode", "mode", ""), ("ms", "ms", ".2f"), ("frame_ms", "frame ms", ".1f"),
           ("mae_all", "MAE all", ".5f"), ("mae_edges", "MAE edges", ".5f"), ("rmse_edges", "RMSE edges", ".5f"),
           ("psnr_all", "PSNR all", ".2f"),
           ("psnr_edges", "PSNR edges", ".2f"), ("note", "note", "")]
MB_SAMPLES = (2, 4, 8, 16, 32)
SHUTTER_SPEED = 0.015  # the camera slides so that the scene moves this fraction of the width over the shutter


def errors(image: np.ndarray, ref: np.ndarray, edges: np.ndarray) -> dict:
    d = np.abs(image.astype(np.float64) - ref).mean(axis=-1)

    def psnr(x):
        mse = float(np.mean(x * x))
        return float("inf") if mse == 0 else float(10 * np.log10(1.0 / mse))

    return {"mae_all": float(d.mean()), "mae_edges": float(d[edges].mean()) if edges.any() else 0.0,
            "rmse_edges": float(np.sqrt(np.mean(d[edges] ** 2))) if edges.any() else 0.0,
            "psnr_all": psnr(d), "psnr_edges": psnr(d[edges]) if edges.any() else float("inf"), "edge_pixels": int(edges.sum())}


def aa_rows(make, scene, camera, size, frames) -> list[dict]:
    base = without_filters(keep=AA)
    ref = supersampled(make, scene, camera, base, size, 2, 2)
    edges = edge_mask(make(size).render(scene, camera, without_filters(render__view="albedo")))
    rows = Rows()
    none_ms = None
    for mode in ("none", "fxaa", "mask", "smaa"):
        s = without_filters(keep=AA, aa__mode=mode)
        timed = timed_frames(make(size), scene, camera, s, frames)
        frame, frame_ms, aa_ms = timed[-1], median_of(timed), median_of(timed, ("antialias",))
        none_ms = frame_ms if mode == "none" else none_ms
        rows.append({"filter": "aa", "mode": mode, "ms": aa_ms, "frame_ms": frame_ms,
                     **errors(frame.image() / 255.0, ref, edges), "note": ""})
    # SSAA 2x: two samples per pixel, side by side (the projection keeps the image's aspect).
    s = without_filters()
    aspect = size[0] / size[1]
    big_ms, big = median_ms(make((size[0] * 2, size[1])), scene, camera, s, None, frames, aspect=aspect)
    img = box_downsample(big.image(), 2, 1)
    rows.append({"filter": "aa", "mode": "ssaa 2x", "ms": big_ms - none_ms, "frame_ms": big_ms,
                 **errors(img, ref, edges), "note": "2 x 1 samples; ms is the frame's extra cost"})
    rows += accumulate_rows(make(size), scene, camera, ref, edges)
    rows.append({"filter": "aa", "mode": "reference", "ms": float("nan"), "frame_ms": float("nan"), "mae_all": 0.0,
                 "mae_edges": 0.0, "rmse_edges": 0.0, "psnr_all": float("inf"), "psnr_edges": float("inf"), "edge_pixels": int(edges.sum()),
                 "note": "4x pixels (2 x 2), box filter in linear light"})
    return rows


def accumulate_rows(renderer, scene, camera, ref, edges, counts=(4, 16, 64)) -> list[dict]:
    """Still-frame refinement (render(refine=True)): N still frames averaged, against the same
    reference. ms: the N frames' total wall time (fenced), from the first to the N-th."""
    from time import perf_counter

    s = without_filters(keep=AA)
    s.render.refine_frames = max(counts)
    rows = Rows()
    renderer.render(scene, camera, s)  # compile outside the timing
    renderer.ctx.finish()
    t0 = perf_counter()
    for n in range(1, max(counts) + 1):
        frame = renderer.render(scene, camera, s, refine=True)
        if n in counts:
            frame.image()  # waits for the frame
            rows.append({"filter": "aa", "mode": f"accumulate {n}", "ms": (perf_counter() - t0) * 1e3,
                         "frame_ms": float("nan"), **errors(frame.image() / 255.0, ref, edges),
                         "note": f"{n} still frames at Halton (2, 3) sub-pixel positions; ms: all {n} frames"})
    return rows


def motion_rows(make, scene, camera, size, frames, subframes: int = 32) -> list[dict]:
    r = make(size)
    distance = float(np.linalg.norm(np.subtract(camera.target, camera.position)))
    right = np.cross(camera.forward, [0.0, 1.0, 0.0])
    right /= np.linalg.norm(right)
    focal_px = 0.5 * size[1] / np.tan(np.radians(camera.fov_y) / 2)
    step = right * (SHUTTER_SPEED * size[0]) * distance / focal_px  # pixels at the target's depth
    prev = camera.translated(-step)
    shutter = 1.0 / 30.0
    ref = shutter_average(r, scene, camera, without_filters(keep=AA), 0.0, shutter, prev, subframes)
    edges = edge_mask(r.render(scene, camera, without_filters(keep=BEFORE_AA, render__view="albedo")))
    rows = Rows()
    for n in (0,) + MB_SAMPLES:
        s = without_filters(keep=AA, aa__mode="none")
        s.motion_blur.enabled = n > 0
        s.motion_blur.samples = max(n, 1)
        timed = timed_frames(r, scene, camera, s, frames, shutter=shutter, previous_camera=prev)
        frame, ms, frame_ms = timed[-1], median_of(timed, ("motion_blur",)), median_of(timed)
        img = display(frame.target("hdr")[..., :3].astype(np.float64), s.render.exposure, s.render.tonemap)
        vel = np.linalg.norm(frame.target("velocity").astype(np.float32), axis=-1) if n else None
        rows.append({"filter": "motion_blur", "mode": f"{n} samples" if n else "off", "ms": ms, "frame_ms": frame_ms,
                     **errors(img, ref, edges),
                     "note": f"reference: {subframes} sub-frames" + (f"; median speed {np.median(vel):.1f} px" if n else "")})
    return rows


def bloom_rows(make, scene, camera, size, frames) -> list[dict]:
    """Each chain against the float64 chain. The GPU's image is its light plus its glow: the
    chain's top level (bloom_0) brought to the image by the last tent in float64, the step the
    tone map takes (and the test suite checks the tone map's fused composite against)."""
    from viewer.reference.bloom import bloom_added, bloom_reference
    from viewer.render.settings import Settings

    r = make(size)
    rows = Rows()
    for levels in (4, 6, 8):
        s = Settings()
        s.aa.mode = "none"
        s.motion_blur.enabled = False
        s.bloom.levels = levels
        off = s.copy()
        off.bloom.enabled = False
        base = r.render(scene, camera, off)
        hdr = base.target("hdr")[..., :3].astype(np.float64)
        emissive = base.target("emissive")[..., :3].astype(np.float64)
        timed = timed_frames(r, scene, camera, s, frames)
        frame, ms = timed[-1], median_of(timed, ("bloom",))
        ref = display(hdr + bloom_reference(hdr, emissive, s.bloom, s.render.exposure), s.render.exposure, s.render.tonemap)
        glow = bloom_added(frame.target("bloom_0")[..., :3].astype(np.float64), size, s.bloom, s.render.exposure)
        img = display(frame.target("hdr")[..., :3].astype(np.float64) + glow, s.render.exposure, s.render.tonemap)
        rows.append({"filter": "bloom", "mode": f"{levels} levels", "ms": ms, "frame_ms": median_of(timed),
                     **errors(img, ref, np.zeros(img.shape[:2], bool)), "note": "reference: the same chain in float64 on the CPU"})
    return rows


def run(spec="demo:atrium", size=(1280, 720), frames=5, log=progress, orbit_frames: int = 32) -> list[dict]:
    from viewer.scene import load_scene

    scene = load_scene(spec)
    from viewer.render.gpu.context import create_headless_context, release_context

    camera = scene.default_camera(size[0] / size[1])
    ctx = create_headless_context()
    session = Session(ctx, timing="fence")
    try:
        rows = aa_rows(session.renderer, scene, camera, size, frames)
        log("aa done")
        rows += motion_rows(session.renderer, scene, camera, size, frames)
        log("motion blur done")
        rows += bloom_rows(session.renderer, scene, camera, size, frames)
        log("bloom done")
        from viewer.bench.temporal import orbit_rows

        if orbit_frames > 0:
            rows += orbit_rows(session.renderer, scene, camera, size, frames, orbit_frames)
    finally:
        session.release()
        release_context(ctx)
    for row in rows:
        row["scene"] = spec
        row["size"] = f"{size[0]}x{size[1]}"
    return rows


ORBIT_COLUMNS = [("mode", "mode", ""), ("rmse_edges", "RMSE edges", ".5f"), ("ratio_to_none", "x no AA", ".3f"),
                 ("ratio_after_3", "x no AA from frame 4", ".3f"), ("ms", "AA pass ms", ".2f"), ("note", "note", "")]


def table(rows) -> str:
    still = [r for r in rows if r["filter"] != "aa orbit"]
    orbit = [r for r in rows if r["filter"] == "aa orbit"]
    out = markdown_table(still, COLUMNS)
    if orbit:
        out += "\n\n### While the view moves (temporal AA beside the single-frame modes)\n\n" + markdown_table(orbit, ORBIT_COLUMNS)
    return out


def plot(rows, path) -> None:
    with figure(path, 1, 2, figsize=(11, 4.2)) as (fig, axes):
        panels = (("aa", "antialiasing: RMS error on edge pixels (still)", "rmse_edges"),
                  ("motion_blur", "motion blur: MAE on all pixels", "mae_all"))
        for ax, (kind, title, key) in zip(axes, panels):
            rs = [r for r in rows if r["filter"] == kind and np.isfinite(r["ms"])]
            for i, r in enumerate(rs):
                ax.scatter(r["ms"], r[key], s=40)
                # Alternate above and below: neighbouring modes often cost and score nearly the same.
                ax.annotate(r["mode"], (r["ms"], r[key]), textcoords="offset points",
                            xytext=(5, 5 if i % 2 == 0 else -12), fontsize=8)
            if kind == "motion_blur":
                pts = sorted((r["ms"], r[key]) for r in rs if r["mode"] != "off")
                ax.plot(*zip(*pts), linestyle=":", alpha=0.5)
            if kind == "aa":  # from a few ms (FXAA, SMAA) to seconds (accumulation): log beyond 10 ms
                ax.set_xscale("symlog", linthresh=10.0)
            ax.margins(x=0.15, y=0.1)
            ax.set_xlabel("filter ms (median, fenced; SSAA: the frame's extra ms)")
            ax.set_ylabel(("RMS error" if key.startswith("rmse") else "MAE") + " against the reference")
            ax.set_title(f"{title} ({rs[0]['size'] if rs else ''})")
            ax.grid(True, which="both", alpha=0.3)


def main(args) -> int:
    from viewer.cli import parse_size

    rows = run(args.scene, parse_size(args.size), args.frames, orbit_frames=getattr(args, "orbit_frames", 32))
    return report(rows, table(rows), plot, args)
