"""The `--gbuffer-out DIR` contract: the G-buffer decoded into world-space numpy arrays.

Files (row 0 = top row of the image, pixel (x, y) centred at (x + 0.5, y + 0.5)):
- camera.json: {"width", "height", "view", "projection", "type", "near", "far"}; 4x4 nested lists
  in math order (numpy.array(glm_matrix)), world->view and view->clip, OpenGL conventions; "type"
  is "perspective" or "orthographic"; "far" is null for an infinite far plane.
- position.npy: float32 (H, W, 3) world position, NaN where there is no geometry.
- normal.npy: float32 (H, W, 3) world-space unit shading normal, NaN in the background.
- depth.npy: float32 (H, W) positive linear view depth, +inf in the background.
- albedo.npy: float32 (H, W, 3) linear base colour, NaN in the background.
- ao.npy: float32 (H, W), the AO that lighting used (after blur, intensity applied), 1 =
  unoccluded, NaN in the background; all 1 where SSAO is off.
- settings.json: the full effective settings.
Positions are rebuilt from the linear depth target in float64, exactly as lighting does.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from viewer.errors import ViewerError


def decode_octahedral(enc: np.ndarray) -> np.ndarray:
    """(..., 2) RG16 unorm (uint16) -> (..., 3) unit vectors, float64 (see common/gbuffer.glsl)."""
    f = enc.astype(np.float64) / 65535.0 * 2.0 - 1.0
    n = np.concatenate([f, (1.0 - np.abs(f[..., :1]) - np.abs(f[..., 1:]))], axis=-1)
    t = np.clip(-n[..., 2:], 0.0, 1.0)
    n[..., :2] += np.where(n[..., :2] >= 0.0, -t, t)
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


def srgb_to_linear(u8: np.ndarray) -> np.ndarray:
    c = u8.astype(np.float64) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def gbuffer_arrays(frame) -> dict[str, np.ndarray]:
    """Decode a frame's G-buffer (the frame must have run the gbuffer pass)."""
    vdepth = frame.target("vdepth").astype(np.float64)
    bg = ~(vdepth > 0.0)
    cam = frame.camera
    position = cam.position + cam.relative_positions(vdepth)
    normal = decode_octahedral(frame.target("normal"))
    albedo = srgb_to_linear(frame.target("albedo")[..., :3])
    for a in (position, normal, albedo):
        a[bg] = np.nan
    depth = np.where(bg, np.inf, vdepth)
    ao = lit_ao(frame)
    ao[bg] = np.nan
    return {
        "position": position.astype(np.float32),
        "normal": normal.astype(np.float32),
        "depth": depth.astype(np.float32),
        "albedo": albedo.astype(np.float32),
        "ao": ao.astype(np.float32),
    }


def upsample_nearest(a: np.ndarray, shape) -> np.ndarray:
    """`a` at `shape` (rows, columns), each pixel taking the texel its centre falls in."""
    ys = np.minimum(((np.arange(shape[0]) + 0.5) * a.shape[0] / shape[0]).astype(int), a.shape[0] - 1)
    xs = np.minimum(((np.arange(shape[1]) + 0.5) * a.shape[1] / shape[1]).astype(int), a.shape[1] - 1)
    return a[ys][:, xs]


def lit_ao(frame) -> np.ndarray:
    """The AO lighting multiplied by, at frame resolution: 1 - intensity x (1 - ao)."""
    w, h = frame.size
    name = frame.plan.produced("ao")  # the AO lighting used, if AO ran
    if name is None:
        return np.ones((h, w))
    ao = frame.target(name).astype(np.float64)
    if ao.shape != (h, w):  # half resolution: nearest texel
        ao = upsample_nearest(ao, (h, w))
    return np.clip(1.0 - frame.settings.ssao.intensity * (1.0 - ao), 0.0, 1.0)


def camera_json(frame) -> dict:
    cam = frame.camera
    w, h = frame.size
    return {"width": w, "height": h, "view": cam.view.tolist(), "projection": cam.projection.tolist(),
            "type": cam.camera.projection, "near": cam.near, "far": cam.far if np.isfinite(cam.far) else None}


def write_gbuffer(frame, out_dir, extra: dict[str, np.ndarray] | None = None) -> list[Path]:
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ViewerError(f"cannot create the folder ({exc.strerror})", str(out)) from None
    written = []
    for name, array in {**gbuffer_arrays(frame), **(extra or {})}.items():
        path = out / f"{name}.npy"
        np.save(path, array)
        written.append(path)
    (out / "camera.json").write_text(json.dumps(camera_json(frame), indent=2) + "\n")
    (out / "settings.json").write_text(json.dumps(frame.settings.to_dict(), indent=2) + "\n")
    return written + [out / "camera.json", out / "settings.json"]
