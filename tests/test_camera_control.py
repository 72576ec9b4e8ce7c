"""The camera controllers, without a window."""

from __future__ import annotations

import numpy as np

from viewer.app.camera_control import CameraController
from viewer.scene.model import Camera

BOUNDS = (np.array([-1.0, 0.0, -1.0]), np.array([1.0, 2.0, 1.0]))


def controller():
    return CameraController.from_camera(Camera((0, 1, 5), (0, 1, 0)), BOUNDS)


def test_round_trip_from_camera():
    c = controller()
    assert np.allclose(c.eye, [0, 1, 5]) and np.allclose(c.target, [0, 1, 0])


def test_orbit_keeps_distance_and_target():
    c = controller()
    c.rotate(200, -80)
    assert np.isclose(np.linalg.norm(c.eye - c.target), 5.0) and np.allclose(c.target, [0, 1, 0])
    c.rotate(0, 10_000)  # pitch is clamped short of the pole: the basis stays valid
    assert np.all(np.isfinite(c.camera().view_matrix()))


def test_zoom_and_pan():
    c = controller()
    c.zoom(2)
    assert c.distance < 5.0
    c.pan(100, 0, 500)
    assert c.target[0] < 0  # dragging right moves the scene right: the target goes left


def test_fly_moves_eye_and_target_together():
    c = controller()
    c.mode = "fly"
    eye, target = c.eye.copy(), c.target.copy()
    c.fly_step({"w"}, 1.0)
    assert np.allclose(c.eye - eye, c.target - target) and c.eye[2] < eye[2]
    eye = c.eye.copy()
    c.rotate(50, 0)  # looking around keeps the eye in place
    assert np.allclose(c.eye, eye)


def test_clip_planes_follow_the_scene():
    for scale in (1e-3, 1.0, 1e4):
        lo, hi = BOUNDS[0] * scale, BOUNDS[1] * scale
        c = CameraController.from_camera(Camera((0, scale, 5 * scale), (0, scale, 0)), (lo, hi))
        cam = c.camera()
        assert 0 < cam.near < 4 * scale < cam.far < 10 * scale
