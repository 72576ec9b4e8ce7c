"""The rasterised G-buffer against a ray-cast one (trimesh + Embree), same camera, one ray per
pixel centre. Bounds: p99 normal angle <= 1 degree and p99 position error <= 1e-3 x depth on
pixels both cover; coverage disagrees on at most 1 % of covered pixels, all on silhouettes."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from conftest import save_failure, scene, shared_asset
from viewer.reference.raycast import raycast_gbuffer
from viewer.render.gpu.export import gbuffer_arrays
from viewer.render.settings import Settings
from viewer.scene.model import Camera

SIZE = (200, 150)


def _cases():
    return [
        ("demo:cornell", None),
        ("DamagedHelmet/glTF-Binary/DamagedHelmet.glb", (0.8, 0.3, 1.0)),
        ("StanfordBunny/stanford-bunny.obj", (-0.6, 0.4, 1.0)),
        ("demo:atrium", None),
    ]


def _load(spec):
    if spec.startswith("demo:"):
        return scene(spec)
    return scene(str(shared_asset(spec)))


def oracle_errors(make_renderer, sc, camera):
    settings = Settings()
    settings.render.view = "albedo"  # the G-buffer alone
    settings.materials.normal_maps = False  # the oracle interpolates vertex normals
    frame = make_renderer(SIZE).render(sc, camera, settings)
    raster = gbuffer_arrays(frame)
    ref = raycast_gbuffer(sc, camera, SIZE)
    r_hit = np.isfinite(raster["depth"])
    o_hit = ref["hit"]
    both = r_hit & o_hit
    # A pixel is on a silhouette when the oracle's coverage or triangle changes within 1 px.
    edges = ndimage.binary_dilation(o_hit != ndimage.binary_erosion(o_hit), iterations=1)
    depth_jump = np.zeros_like(o_hit)
    d = np.where(o_hit, ref["depth"], 0.0)
    grad = np.maximum(np.abs(np.diff(d, axis=0, prepend=d[:1])), np.abs(np.diff(d, axis=1, prepend=d[:, :1])))
    depth_jump |= grad > 0.05 * np.maximum(d, 1e-9)
    silhouette = ndimage.binary_dilation(edges | depth_jump, iterations=1)
    inner = both & ~silhouette
    cos = np.clip(np.sum(raster["normal"][inner] * ref["normal"][inner], axis=-1), -1, 1)
    angle = np.degrees(np.arccos(cos))
    pos_rel = np.linalg.norm(raster["position"][inner] - ref["position"][inner], axis=-1) / ref["depth"][inner]
    depth_rel = np.abs(raster["depth"][inner] - ref["depth"][inner]) / ref["depth"][inner]
    disagree = r_hit != o_hit
    return {
        "angle_p99": float(np.percentile(angle, 99)),
        "pos_p99": float(np.percentile(pos_rel, 99)),
        "depth_p99": float(np.percentile(depth_rel, 99)),
        "coverage_disagree": float(disagree.sum() / max(o_hit.sum(), 1)),
        "off_silhouette_disagree": int((disagree & ~silhouette).sum()),
        "covered": int(o_hit.sum()),
        "frame": frame,
        "raster": raster,
        "ref": ref,
    }


@pytest.mark.parametrize("spec,direction", _cases(), ids=lambda v: str(v).split("/")[0])
def test_gbuffer_matches_raycast(make_renderer, spec, direction):
    sc = _load(spec)
    camera = sc.camera if direction is None else Camera.framing(sc.bounds(), direction=direction, aspect=SIZE[0] / SIZE[1])
    e = oracle_errors(make_renderer, sc, camera)
    if e["angle_p99"] > 1.0 or e["pos_p99"] > 1e-3 or e["coverage_disagree"] > 0.01:
        cov = np.zeros(SIZE[::-1] + (3,), np.uint8)
        cov[..., 0] = np.isfinite(e["raster"]["depth"]) * 255
        cov[..., 1] = e["ref"]["hit"] * 255
        save_failure(f"oracle_{spec.split('/')[0].replace(':', '_')}", coverage=cov)
    print(spec, {k: e[k] for k in ("angle_p99", "pos_p99", "depth_p99", "coverage_disagree", "covered")})
    assert e["covered"] > 0.1 * SIZE[0] * SIZE[1], "the camera must see the scene"
    assert e["angle_p99"] <= 1.0, e
    assert e["pos_p99"] <= 1e-3, e
    assert e["depth_p99"] <= 1e-3, e
    assert e["coverage_disagree"] <= 0.01, e
    assert e["off_silhouette_disagree"] == 0, e


def test_optional_position_target_agrees_with_reconstruction(make_renderer):
    """The explicit RGBA32F position target (for the precision study) matches depth reconstruction."""
    s = Settings()
    s.render.view = "albedo"
    s.gbuffer.position_target = True
    frame = make_renderer(SIZE).render(scene("demo:cornell"), None, s)
    stored = frame.target("position")[..., :3].astype(np.float64) + frame.camera.position
    rebuilt = gbuffer_arrays(frame)["position"].astype(np.float64)
    fg = np.isfinite(rebuilt[..., 0])
    err = np.linalg.norm(stored[fg] - rebuilt[fg], axis=-1) / gbuffer_arrays(frame)["depth"][fg]
    assert fg.sum() > 10000 and float(err.max()) < 1e-5
    assert "position" in frame.plan.targets
