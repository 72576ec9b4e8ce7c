"""The frame's passes, from the registry, and a plan made without GL (for `viewer plan`, tests)."""

from __future__ import annotations

from viewer.render.graph import registry
from viewer.render.camera import FrameCamera
from viewer.render.graph.framegraph import Pass, Plan, plan_frame
from viewer.render.graph.scene_traits import SceneTraits, scale_between
from viewer.render.graph.views import find_view
from viewer.scene.environment import frame_environment


def standard_passes() -> list[Pass]:
    """One instance of every registered pass, in frame order."""
    return [cls() for cls in registry.pass_classes()]


def default_frame_camera(scene, size: tuple[int, int], render_size: tuple[int, int]) -> FrameCamera:
    """The scene's default view at the render size, with the output's aspect."""
    return FrameCamera.build(scene.default_camera(size[0] / size[1]), render_size, size[0] / size[1])


def plan(scene, settings, size: tuple[int, int] = (1280, 720), passes: list[Pass] | None = None, inputs=(),
         render_size: tuple[int, int] | None = None, software: bool = True, time: float = 0.0,
         shutter: float | None = None, playing: bool = True, camera=None) -> Plan:
    """The frame plan for a scene, settings (whose render.view is the output) and size, seen from
    `camera` (default: the scene's default view). No GL: `software` says whether it is for a
    software rasteriser (llvmpipe, the default) or a GPU. Which frame: with `playing`, one of the
    window's while the clip plays (whatever animates is moving); else the one instant `time` that
    `viewer render` draws, with the motion of the `shutter` seconds before it, if given."""
    render_size = render_size or size
    if camera is None:
        camera = default_frame_camera(scene, size, render_size)
    else:
        camera = FrameCamera.build(camera, render_size, size[0] / size[1])
    animated = None if playing else moves_over(scene, time, shutter)
    traits = SceneTraits.of(scene, inputs, upscaled=render_size != size, animated=animated,
                            render_scale=scale_between(render_size, size), software=software,
                            environment=frame_environment(scene, settings),
                            environment_intensity=settings.lighting.environment_intensity, camera=camera)
    return plan_frame(passes or standard_passes(), traits, settings, find_view(settings.render.view), size, render_size)


def moves_over(scene, time: float, shutter: float | None) -> bool:
    """Whether a mesh moves on screen during the shutter before `time` (as the renderer decides:
    the pose at the start of the shutter differs from the pose at its end)."""
    return bool(shutter is not None and scene.geometry_animated
                and not scene.pose(time).same_as(scene.pose(time - shutter)))


def describe_frame(scene, time: float, shutter: float | None, playing: bool) -> str:
    """Which frame a plan is of, in words, for `viewer plan`."""
    if playing:
        return "the window playing the clip: whatever animates is moving (velocity and motion blur where the scene moves)"
    if shutter is not None:
        moving = "meshes move" if moves_over(scene, time, shutter) else "nothing moves in it"
        return f"t = {time:g} s with the motion of the {shutter:g} s before it ({moving}), as `viewer render --time {time:g} --shutter {shutter:g}` draws it"
    hint = "; --shutter S plans the motion of the S seconds before it, --playing the window playing the clip" \
        if scene.geometry_animated else ""
    return f"one instant, t = {time:g} s, as `viewer render --time {time:g}` draws it (no motion{hint})"
