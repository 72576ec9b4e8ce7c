"""Named cameras that benchmarks and tests share: views that see the effect being measured.

For AO these are "cameras that see real occlusion": corners, column bases, creases, with the
occluders on screen. Scenes from ../shared/assets are framed from a fixed direction instead.
"""

from __future__ import annotations

from viewer.scene.model import Camera, Scene, fit_clip_planes

AO_VIEWS = {
    "demo:atrium": Camera((-5.0, 3.0, 3.0), (0.0, 0.5, 0.0), fov_y=60.0),
    "demo:cornell": Camera((0.3, 0.9, 2.6), (-0.1, 0.4, -0.2), fov_y=45.0),
    "CornellBox-Original.obj": Camera((0.3, 0.9, 2.6), (-0.1, 0.4, -0.2), fov_y=45.0),
    "DamagedHelmet.glb": Camera((1.25, 0.25, 1.45), (0.1, -0.05, 0.1), fov_y=45.0),
}
FRAMING_DIRECTION = (0.8, 0.3, 1.0)


def ao_camera(scene: Scene, aspect: float) -> Camera:
    """The AO view of a scene: a named one, else the scene framed from FRAMING_DIRECTION."""
    cam = AO_VIEWS.get(scene.name)
    if cam is None:
        return Camera.framing(scene.bounds(), direction=FRAMING_DIRECTION, aspect=aspect)
    cam = Camera(cam.position, cam.target, cam.up, cam.fov_y)
    cam.near, cam.far = fit_clip_planes(cam.position, scene.bounds())
    return cam
