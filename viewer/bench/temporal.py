"""Temporal AA against the single-frame AA modes while the view moves (`bench filters`' orbit rows).

A scripted orbit: the camera turns ORBIT_DEGREES a frame about its target (demo:atrium's scene
then moves up to about a pixel a frame at ORBIT_SIZE: sub-pixel motion, where resampling the
history costs most), ORBIT_FRAMES frames. Every frame's edge error is taken against the 8 x 8 supersampled image of the same pose;
the row's RMSE pools every frame's edge pixels, and its ratio is to no AA over the same orbit.
TAA runs at render scale 1 and 0.5 (resolved up to the output size); the others at scale 1. The
references are 64x the pixels of each pose, so the orbit is rendered small (ORBIT_SIZE).

The history floor rows: the supersampled image of an earlier pose reprojected to each pose as
the resolve reprojects its history (viewer/bench/reprojection.py). No resolve that keeps one
colour per output pixel starts from a better history, so below that floor only the current frame
can bring the error.

The cost rows time the AA pass alone at the bench's size while the camera orbits (the TAA pass
then reads the velocity target; it is cheaper with a still camera), fenced medians.
"""

from __future__ import annotations

import numpy as np

from viewer.bench.common import Rows, progress
from viewer.bench.references import edge_mask, orbit_camera, supersampled
from viewer.render.settings import without_filters

ORBIT_FRAMES = 32
ORBIT_DEGREES = 0.4
ORBIT_SIZE = (320, 180)
AA = ("aa",)
MODES = (("none", 1.0), ("fxaa", 1.0), ("smaa", 1.0), ("taa", 1.0), ("taa", 0.5))
# The history floor rows: a perfect history reprojected this many frames (at render scale 0.5 a
# pixel gets a sample of its own about one frame in four).
FLOOR_STEPS = (1, 4)


def orbit_references(make, scene, camera, size, frames):
    """Per pose: the camera, its 8 x 8 supersampled image and its geometric edges."""
    big, small = make((size[0] * 8, size[1] * 8)), make(size)
    poses = []
    for k in range(frames):
        cam = orbit_camera(camera, ORBIT_DEGREES * k)
        ref = supersampled(lambda _: big, scene, cam, without_filters(keep=AA), size, 8, 8)
        poses.append((cam, ref, edge_mask(small.render(scene, cam, without_filters(render__view="albedo")))))
    return poses


def orbit_errors(renderer, scene, poses, mode: str, motion: list | None = None, images: list | None = None) -> list:
    """Each frame's (sum of squared edge errors, edge pixels) over the orbit. With `motion` (a
    list, TAA only), each frame's velocity and view depth targets are appended to it; with
    `images`, each frame's picture."""
    s = without_filters(keep=AA, aa__mode=mode)
    out = []
    for k, (cam, ref, edges) in enumerate(poses):
        frame = renderer.render(scene, cam, s)
        image = frame.image() / 255.0
        d = np.abs(image - ref).mean(axis=-1)[edges]
        out.append((float(np.sum(d * d)), int(edges.sum())))
        if motion is not None:
            motion.append((frame.target("velocity") if k > 0 else None, frame.target("vdepth")))
        if images is not None:
            images.append(image)
    return out


def history_floor(poses, motion, plain_images, steps: int) -> float:
    """The ratio to no AA of: per pose from `steps` on, the supersampled image of the pose `steps`
    frames before, reprojected frame by frame to this one (viewer/bench/reprojection.py), against
    this pose's; on the edge pixels where the history held all along (on screen, no disocclusion:
    elsewhere the resolve rejects it), the no AA frames' error taken on the same pixels."""
    from viewer.bench.reprojection import reproject

    floor = plain = 0.0
    for k in range(steps, len(poses)):
        image, kept = poses[k - steps][1], None
        for j in range(k - steps + 1, k + 1):
            image, valid = reproject(image, *motion[j], motion[j - 1][1])
            kept = valid if kept is None else valid & kept  # (a pixel's own path, near enough)
        ref, edges = poses[k][1], poses[k][2] & kept
        floor += float(np.sum(np.abs(image - ref).mean(axis=-1)[edges] ** 2))
        plain += float(np.sum(np.abs(plain_images[k] - ref).mean(axis=-1)[edges] ** 2))
    return float(np.sqrt(floor / max(plain, 1e-30)))


def pooled(errors) -> float:
    return float(np.sqrt(sum(e for e, _ in errors) / max(sum(n for _, n in errors), 1)))


def orbit_rows(make, scene, camera, size, frames, orbit_frames: int = ORBIT_FRAMES) -> list[dict]:
    from viewer.render.renderer import Renderer

    progress(f"orbit: {orbit_frames} poses' 8 x 8 references at {ORBIT_SIZE[0]}x{ORBIT_SIZE[1]} ...")
    poses = orbit_references(make, scene, camera, ORBIT_SIZE, orbit_frames)
    ms = aa_pass_ms(make(size), scene, camera, frames)
    rows = Rows()
    none = None
    motion, plain_images = [], []
    for mode, scale in MODES:
        render = (round(ORBIT_SIZE[0] * scale), round(ORBIT_SIZE[1] * scale))
        r = Renderer(make(ORBIT_SIZE).ctx, ORBIT_SIZE, render_size=render)
        try:
            errors = orbit_errors(r, scene, poses, mode, motion if (mode, scale) == ("taa", 1.0) else None,
                                  plain_images if mode == "none" else None)
        finally:
            r.release()
        rmse = pooled(errors)
        none = rmse if mode == "none" else none
        after3 = pooled(errors[3:]) if len(errors) > 3 else float("nan")
        rows.append({"filter": "aa orbit", "mode": f"{mode} scale {scale:g}", "ms": ms.get(mode, float("nan")) if scale == 1 else float("nan"),
                     "frame_ms": float("nan"), "mae_all": float("nan"), "mae_edges": float("nan"), "rmse_edges": rmse,
                     "psnr_all": float("nan"), "psnr_edges": float("nan"), "ratio_to_none": rmse / none,
                     "ratio_after_3": after3 / pooled(none_errors[3:]) if mode != "none" and len(errors) > 3 else 1.0,
                     "note": f"{orbit_frames} frames turning {ORBIT_DEGREES} deg each at {ORBIT_SIZE[0]}x{ORBIT_SIZE[1]}, "
                             f"each against its pose's 8 x 8 image; ms: the AA pass at {size[0]}x{size[1]} while orbiting "
                             f"(TAA's with its tone map's extra)"})
        if mode == "none":
            none_errors = errors
    for steps in FLOOR_STEPS:
        if len(poses) > steps:
            floor = history_floor(poses, motion, plain_images, steps)
            rows.append({"filter": "aa orbit", "mode": f"history floor, {steps} reprojection{'s' if steps > 1 else ''}",
                         "ms": float("nan"), "frame_ms": float("nan"), "mae_all": float("nan"), "mae_edges": float("nan"),
                         "rmse_edges": float("nan"), "psnr_all": float("nan"), "psnr_edges": float("nan"),
                         "ratio_to_none": floor, "ratio_after_3": float("nan"),
                         "note": f"the supersampled image {steps} pose(s) back, reprojected as the resolve does "
                                 f"(nearest surface's velocity, Catmull-Rom), on the edge pixels where it held all along: "
                                 f"what an output-size history brings before the current frame adds to it"})
    return rows


def aa_pass_ms(renderer, scene, camera, frames) -> dict:
    """Median ms of each mode's AA pass while the camera orbits, the modes interleaved frame by
    frame. TAA's includes what it adds to the tone map (linear half floats and an encoded copy
    for it, against SMAA's tone map), which works for it."""
    from viewer.render.settings import Settings

    settings = {}
    for mode in ("fxaa", "smaa", "taa"):
        settings[mode] = Settings()
        settings[mode].aa.mode = mode
        settings[mode].profile.fence = True
    from viewer.render.renderer import Renderer

    times = {mode: [] for mode in settings}
    tonemap = {mode: [] for mode in settings}
    # A renderer each (the given one for the first): TAA's history must follow its own frames.
    renderers = {mode: renderer if k == 0 else Renderer(renderer.ctx, renderer.size, timing="fence")
                 for k, mode in enumerate(settings)}
    try:
        for k in range(frames + 2):
            cam = orbit_camera(camera, ORBIT_DEGREES * k)
            for mode, s in settings.items():
                f = renderers[mode].render(scene, cam, s)
                if k >= 2:  # the first frames compile and fill the history
                    times[mode].append(f.timings.get("taa" if mode == "taa" else "antialias", float("nan")))
                    tonemap[mode].append(f.timings.get("tonemap", float("nan")))
    finally:
        for mode, r in renderers.items():
            if r is not renderer:
                r.release()
    ms = {mode: float(np.median(t)) for mode, t in times.items()}
    ms["taa"] += float(np.median(tonemap["taa"]) - np.median(tonemap["smaa"]))
    return ms
