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
# Interior views, where screen-space AO runs out: occluders behind the first depth layer, above
# the view, beyond the screen's edge. The first view of each scene is its default AO view.
AO_INTERIOR_VIEWS = {
    "demo:atrium": {"arcade": Camera((-10.5, 1.7, 7.6), (9.0, 1.5, 7.2), fov_y=60.0)},  # under the arcade, along it
    "demo:interior": {
        "hall": Camera((-7.4, 1.6, 0.3), (4.0, 1.5, 0.8), fov_y=60.0),  # columns behind columns, the ceiling above
        "door": Camera((1.5, 1.6, 0.3), (8.0, 1.0, 0.2), fov_y=60.0),  # the back room through its door
    },
}
FRAMING_DIRECTION = (0.8, 0.3, 1.0)


def _fitted(scene: Scene, cam: Camera) -> Camera:
    cam = Camera(cam.position, cam.target, cam.up, cam.fov_y)
    cam.near, cam.far = fit_clip_planes(cam.position, scene.bounds())
    return cam


def ao_camera(scene: Scene, aspect: float) -> Camera:
    """The AO view of a scene: a named one, else the scene framed from FRAMING_DIRECTION."""
    cam = AO_VIEWS.get(scene.name)
    if cam is None:
        interiors = AO_INTERIOR_VIEWS.get(scene.name)
        if interiors:
            return _fitted(scene, next(iter(interiors.values())))
        return Camera.framing(scene.bounds(), direction=FRAMING_DIRECTION, aspect=aspect)
    return _fitted(scene, cam)


def ao_views(scene: Scene, aspect: float) -> list[tuple[str, Camera, bool]]:
    """(name, camera, interior) of every AO view of a scene: its default view, then its interior
    views (a scene whose default view is an interior one lists it once)."""
    interiors = AO_INTERIOR_VIEWS.get(scene.name, {})
    out = [] if scene.name not in AO_VIEWS and interiors else [("default", ao_camera(scene, aspect), False)]
    return out + [(name, _fitted(scene, cam), True) for name, cam in interiors.items()]
