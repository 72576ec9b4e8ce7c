"""The checks the hard cases share (viewer/bench/stability.py): every target finite with every
pass forced on, and the error against each reference: the forward renderer (max LDR difference in
1/255), the ray-cast G-buffer (normal angle, position error relative to depth, pixels showing the
wrong surface) and the float64 CPU shading (relative HDR error)."""

from __future__ import annotations

import numpy as np

from viewer.bench import common
from viewer.reference.raycast import interior
from viewer.render.settings import without_filters
from viewer.scene.model import Camera

SIZE = (160, 96)
FLOAT_DTYPES = ("f2", "f4")


class Session(common.Session):
    default_size = SIZE


def everything():
    from viewer.render.settings import Settings

    s = Settings()
    s.plan.prune = False  # every pass that the settings do not disable runs
    s.motion_blur.enabled = True
    return s


def nonfinite_targets(session: Session, scene, camera, size=SIZE, **changes) -> list[str]:
    """Targets holding NaN or Inf after a frame with every pass forced on (and `changes`,
    group__key=value, e.g. an environment)."""
    s = everything()
    for key, value in changes.items():
        group, leaf = key.split("__")
        setattr(getattr(s, group), leaf, value)
    return nonfinite_in(session.render(scene, camera, s, size, shutter=0.02))


def nonfinite_in(frame) -> list[str]:
    """The float targets of a frame's plan that hold NaN or Inf, read back from the GPU."""
    bad = []
    for name, d in frame.plan.targets.items():
        if (d.depth or d.dtype in FLOAT_DTYPES) and not np.isfinite(frame.target(name).astype(np.float64)).all():
            bad.append(name)
    return bad


def forward_error(session: Session, scene, camera, size=SIZE, techniques=("volumes", "tiled"), **changes) -> float:
    """Max LDR difference (in 1/255) of the deferred techniques against the forward renderer."""
    ref = session.render(scene, camera, without_filters(lighting__technique="forward", **changes), size).image().astype(int)
    worst = 0
    for t in techniques:
        img = session.render(scene, camera, without_filters(lighting__technique=t, **changes), size).image().astype(int)
        worst = max(worst, int(np.abs(img - ref).max()))
    return float(worst)


def oracle_errors(session: Session, scene, camera, size=SIZE, **changes) -> dict:
    """The G-buffer against the ray-cast one: p99 normal angle (degrees), p99 position error / depth,
    and the fraction of covered pixels where the two see surfaces more than 0.1 % of depth apart."""
    from viewer.reference.raycast import raycast_gbuffer
    from viewer.render.gpu.export import gbuffer_arrays

    s = without_filters(render__view="albedo", materials__normal_maps=False, **changes)
    g = gbuffer_arrays(session.render(scene, camera, s, size))
    ref = raycast_gbuffer(scene, camera, size)
    both = np.isfinite(g["depth"]) & ref["hit"]
    inner = both & interior(ref["hit"])
    cos = np.clip(np.sum(g["normal"][inner] * ref["normal"][inner], axis=-1), -1, 1)
    pos = np.linalg.norm(g["position"][inner] - ref["position"][inner], axis=-1) / ref["depth"][inner]
    wrong = np.abs(g["depth"][inner] - ref["depth"][inner]) > 1e-3 * ref["depth"][inner]
    covered = max(int(inner.sum()), 1)
    return {"angle_p99": float(np.percentile(np.degrees(np.arccos(cos)), 99)) if inner.any() else 0.0,
            "position_p99": float(np.percentile(pos, 99)) if inner.any() else 0.0,
            "wrong_surface": float(wrong.sum() / covered), "pixels": int(inner.sum())}


def cpu_relative_error(session: Session, scene, camera, size=SIZE, **changes) -> float:
    """p99 relative error of the HDR target against the float64 CPU shading, away from edges."""
    from viewer.reference.shading import shade

    s = without_filters(**{"shadows__enabled": False, "lighting__environment": "uniform", **changes})
    hdr = session.render(scene, camera, s, size).target("hdr")[..., :3].astype(np.float64)
    ref = shade(scene, camera, size, s)
    m = interior(ref["hit"], ref["triangle"], ref["depth"], depth_step=0.02)
    peak = np.maximum(ref["hdr"].max(axis=-1), 1e-30)
    rel = np.abs(hdr - ref["hdr"]).max(axis=-1) / peak
    return float(np.percentile(rel[m], 99))


def quad_stack_depth(quads, camera: Camera, size) -> np.ndarray:
    """The view depth each pixel centre sees, in float64, from ray-plane intersections (+inf where
    none): exact where Embree's float32 is not, for a scene spanning 0.01 to 50,000 units. The
    camera looks down -z from the origin."""
    from viewer.reference.raycast import camera_rays

    eye, dirs = camera_rays(camera, size)
    best = np.full(dirs.shape[:2], np.inf)
    for depth, x0, x1, y0, y1 in quads:
        t = depth / -dirs[..., 2]
        x, y = dirs[..., 0] * t, dirs[..., 1] * t
        inside = (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1) & (depth >= camera.near)
        best = np.where(inside & (depth < best), depth, best)
    return best
