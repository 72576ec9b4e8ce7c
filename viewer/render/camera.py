"""The camera of one frame, built in float64 on the CPU for camera-relative rendering.

Shaders see world axes with the origin at the camera: every model matrix and light position
has the camera position subtracted in float64 before it becomes float32.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from viewer.scene import transforms
from viewer.scene.model import Camera


@dataclass
class FrameCamera:
    camera: Camera
    size: tuple[int, int]
    position: np.ndarray  # (3,) world
    view: np.ndarray  # world -> view
    projection: np.ndarray  # view -> clip
    view_rot: np.ndarray  # (3, 3)
    view_proj_rel: np.ndarray  # camera-relative world -> clip (GL convention, for CPU maths)
    reversed_z: bool = False
    gl_view_proj_rel: np.ndarray | None = None  # what the rasteriser gets: reversed-Z when on
    jitter: tuple[float, float] = (0.0, 0.0)  # sub-pixel offset of the image, pixels (refinement)
    unjittered: np.ndarray | None = None  # the projection without the jitter (motion is judged on it)

    @classmethod
    def build(cls, camera: Camera, size: tuple[int, int], aspect: float | None = None, reversed_z: bool = False,
              jitter: tuple[float, float] = (0.0, 0.0)) -> "FrameCamera":
        """`aspect` overrides width / height, for images whose pixels are not square (a 2 x 1
        supersampled render, say). `reversed_z` gives the rasteriser a projection with near at
        depth 1 and far at 0 (clip control [0, 1], a float depth buffer; see gbuffer.depth).
        `jitter` moves the image by a fraction of a pixel (x right, y up)."""
        w, h = size
        view = camera.view_matrix()
        unjittered = camera.projection_matrix(aspect or w / h)
        proj = unjittered
        if jitter != (0.0, 0.0):
            proj = unjittered.copy()  # NDC offset 2 j / size: clip.x += offset * w
            if camera.orthographic:  # w = 1
                proj[0, 3] += 2.0 * jitter[0] / w
                proj[1, 3] += 2.0 * jitter[1] / h
            else:  # w = -z
                proj[0, 2] -= 2.0 * jitter[0] / w
                proj[1, 2] -= 2.0 * jitter[1] / h
        rot = np.eye(4)
        rot[:3, :3] = view[:3, :3]
        gl_proj = transforms.reversed_z(proj, camera.near, camera.far) if reversed_z else proj
        return cls(camera, size, np.asarray(camera.position, dtype=np.float64), view, proj, view[:3, :3].copy(), proj @ rot,
                   reversed_z, gl_proj @ rot, tuple(jitter), unjittered)

    # Depth-test state for this camera's depth convention.
    @property
    def depth_clear(self) -> float:
        return 0.0 if self.reversed_z else 1.0

    @property
    def depth_nearer(self) -> str:
        """The depth function that keeps the nearer fragment."""
        return ">" if self.reversed_z else "<"

    @property
    def depth_farther(self) -> str:
        """The function that passes where the fragment is strictly behind the stored depth."""
        return "<" if self.reversed_z else ">"

    @property
    def depth_behind(self) -> str:
        """The function that passes where the fragment is at or behind the stored surface."""
        return "<=" if self.reversed_z else ">="

    @property
    def forward(self) -> np.ndarray:
        return -self.view_rot[2]

    @property
    def near(self) -> float:
        return float(self.camera.near)

    @property
    def far(self) -> float:
        return float(self.camera.far)

    @property
    def orthographic(self) -> bool:
        return self.camera.orthographic

    @property
    def proj_params(self) -> tuple[float, float, float, float]:
        """(P00, P11, c_x, c_y) such that a view point at depth d and NDC (x, y) has view
        x = (x + c_x) / P00 * s and y likewise, s = d in perspective and 1 orthographic."""
        p = self.projection
        if self.orthographic:
            return float(p[0, 0]), float(p[1, 1]), -float(p[0, 3]), -float(p[1, 3])
        return float(p[0, 0]), float(p[1, 1]), float(p[0, 2]), float(p[1, 2])

    @property
    def display_far(self) -> float:
        """The far plane for shaders (an infinite one is passed as 1e30 and shown as near / d)."""
        return min(self.far, 1e30)

    def relative(self, model: np.ndarray) -> np.ndarray:
        """mesh -> camera-relative world, computed in float64."""
        return transforms.translation(-self.position) @ model

    def uniforms(self) -> dict:
        """The values common/camera.glsl declares."""
        return {
            "u_view_rot": transforms.gl_bytes(self.view_rot),
            "u_proj": self.proj_params,
            "u_viewport": tuple(float(v) for v in self.size),
            "u_near": self.near,
            "u_far": self.display_far,
            "u_ortho": 1.0 if self.orthographic else 0.0,
            "u_cam_forward": tuple(self.forward),
        }

    def pixel_rays(self) -> np.ndarray:
        """(H, W, 3) view-space rays through pixel centres with z = -1, row 0 = top (for an
        orthographic camera: the pixel's x, y in the view plane, and z = -1)."""
        w, h = self.size
        p00, p11, p02, p12 = self.proj_params
        xs = (np.arange(w) + 0.5) / w * 2.0 - 1.0
        ys = (np.arange(h) + 0.5) / h * 2.0 - 1.0
        ndc_x, ndc_y = np.meshgrid(xs, ys[::-1])
        return np.stack([(ndc_x + p02) / p00, (ndc_y + p12) / p11, -np.ones_like(ndc_x)], axis=-1)

    def relative_positions(self, view_depth: np.ndarray) -> np.ndarray:
        """(H, W, 3) camera-relative world positions from (H, W) positive linear view depth."""
        r = self.pixel_rays()
        if self.orthographic:
            view = np.concatenate([r[..., :2], -view_depth[..., None]], axis=-1)
        else:
            view = r * view_depth[..., None]
        return view @ self.view_rot  # view -> world is the transpose

    def world_rays(self) -> np.ndarray:
        """(H, W, 3) unit world-space ray directions through pixel centres, row 0 = top."""
        if self.orthographic:
            return np.broadcast_to(self.forward, (self.size[1], self.size[0], 3)).copy()
        d = self.pixel_rays() @ self.view_rot  # view -> world is the transpose
        return d / np.linalg.norm(d, axis=-1, keepdims=True)


def frustum_planes(view_proj: np.ndarray) -> np.ndarray:
    """(6, 4) inward planes (a, b, c, d), normalised, from a clip matrix (Gribb & Hartmann)."""
    m = view_proj
    planes = np.array([m[3] + m[0], m[3] - m[0], m[3] + m[1], m[3] - m[1], m[3] + m[2], m[3] - m[2]])
    norm = np.linalg.norm(planes[:, :3], axis=1, keepdims=True)
    # A plane that rounding made degenerate (the far plane of near 1e-4, far 1e5 in float32) culls
    # nothing: it becomes 0 x + 1 >= 0.
    return np.where(norm > 0, planes / np.where(norm > 0, norm, 1.0), [[0.0, 0.0, 0.0, 1.0]])
