"""Camera controllers: input deltas in, a scene Camera out. No window or GL here.

- Orbit: drag to rotate about the target, wheel to zoom, middle or shift-drag to pan.
- Fly: WASD (Q/E down/up) to move, drag to look.
Speeds follow the scene's size, and near/far are fitted to the scene's bounds every frame, so
that tiny and huge scenes both behave.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from viewer.scene.model import Camera, fit_clip_planes

ROTATE_PER_PIXEL = 0.005  # radians
ZOOM_PER_NOTCH = 0.88
MAX_PITCH = np.radians(89.0)


def _direction(yaw: float, pitch: float) -> np.ndarray:
    """Unit vector from the target towards the eye."""
    return np.array([np.cos(pitch) * np.sin(yaw), np.sin(pitch), np.cos(pitch) * np.cos(yaw)])


@dataclass
class CameraController:
    """State shared by both modes: a target, a distance and two angles."""

    target: np.ndarray = field(default_factory=lambda: np.zeros(3))
    distance: float = 5.0
    yaw: float = 0.0
    pitch: float = 0.0
    fov_y: float = 45.0
    scene_radius: float = 1.0
    bounds: tuple = (np.full(3, -1.0), np.full(3, 1.0))
    mode: str = "orbit"  # or "fly"

    # ---- set-up -----------------------------------------------------------------------
    @classmethod
    def from_camera(cls, camera: Camera, bounds) -> "CameraController":
        eye = np.asarray(camera.position, float)
        target = np.asarray(camera.target, float)
        offset = eye - target
        distance = float(np.linalg.norm(offset)) or 1.0
        d = offset / distance
        c = cls(target=target, distance=distance, yaw=float(np.arctan2(d[0], d[2])), pitch=float(np.arcsin(np.clip(d[1], -1, 1))),
                fov_y=camera.fov_y)
        c.set_bounds(bounds)
        return c

    def set_bounds(self, bounds) -> None:
        lo, hi = (np.asarray(b, float) for b in bounds)
        self.bounds = (lo, hi)
        self.scene_radius = max(float(np.linalg.norm(hi - lo)) / 2.0, 1e-9)

    def frame_scene(self, aspect: float) -> None:
        """F: look at the whole scene from the current direction."""
        cam = Camera.framing(self.bounds, direction=_direction(self.yaw, self.pitch), fov_y=self.fov_y, aspect=aspect)
        self.target = np.asarray(cam.target, float)
        self.distance = float(np.linalg.norm(np.asarray(cam.position) - self.target))

    # ---- input ------------------------------------------------------------------------
    def rotate(self, dx: float, dy: float) -> None:
        """Orbit: turn about the target. Fly: look around, keeping the eye where it is."""
        eye = self.eye
        self.yaw -= dx * ROTATE_PER_PIXEL
        self.pitch = float(np.clip(self.pitch + dy * ROTATE_PER_PIXEL, -MAX_PITCH, MAX_PITCH))
        if self.mode == "fly":
            self.target = eye - _direction(self.yaw, self.pitch) * self.distance

    def pan(self, dx: float, dy: float, viewport_height: int) -> None:
        """Move the target in the view plane so that the scene follows the pointer."""
        right, up, _ = self.basis()
        world_per_pixel = 2.0 * self.distance * np.tan(np.radians(self.fov_y) / 2.0) / max(viewport_height, 1)
        self.target = self.target + (-dx * right + dy * up) * world_per_pixel

    def zoom(self, notches: float) -> None:
        if self.mode == "fly":
            self.move(forward=notches * self.scene_radius * 0.05)
            return
        self.distance = float(np.clip(self.distance * ZOOM_PER_NOTCH ** notches, self.scene_radius * 1e-4, self.scene_radius * 1e3))

    def move(self, forward: float = 0.0, right: float = 0.0, up: float = 0.0) -> None:
        """Fly: translate eye and target together, in world units."""
        r, _, f = self.basis()
        self.target = self.target + f * forward + r * right + np.array([0.0, 1.0, 0.0]) * up

    def fly_step(self, keys: set[str], dt: float) -> None:
        """WASD/QE held for dt seconds; speed is half the scene's radius per second."""
        speed = self.scene_radius * 0.5 * dt
        self.move(forward=speed * (("w" in keys) - ("s" in keys)), right=speed * (("d" in keys) - ("a" in keys)),
                  up=speed * (("e" in keys) - ("q" in keys)))

    # ---- output -----------------------------------------------------------------------
    @property
    def eye(self) -> np.ndarray:
        return self.target + _direction(self.yaw, self.pitch) * self.distance

    def basis(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        f = -_direction(self.yaw, self.pitch)
        r = np.cross(f, [0.0, 1.0, 0.0])
        r /= max(np.linalg.norm(r), 1e-12)
        return r, np.cross(r, f), f

    def camera(self) -> Camera:
        eye = self.eye
        near, far = fit_clip_planes(eye, self.bounds)
        return Camera(tuple(eye), tuple(self.target), (0.0, 1.0, 0.0), self.fov_y, near, far)
