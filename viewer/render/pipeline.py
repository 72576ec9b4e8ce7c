"""The standard passes in execution order, the targets they use, and what each view shows."""

from __future__ import annotations

from viewer.render import gbuffer
from viewer.render.framegraph import Pass, Plan, SceneTraits, plan_frame
from viewer.render.passes.debug_views import DEBUG_VIEWS, DebugViewPass, GBufferOverlayPass
from viewer.render.passes.forward import ForwardPass
from viewer.render.passes.geometry import GBufferPass
from viewer.render.passes.light_volumes import LightCountPass, LightVolumePass
from viewer.render.passes.screen_lighting import ScreenLightingPass
from viewer.render.passes.tonemap import TonemapPass
from viewer.render.targets import TargetDesc

# Targets outside the G-buffer.
TARGETS: dict[str, TargetDesc] = {
    **{t.name: t.desc for t in gbuffer.GBUFFER},
    "depth": gbuffer.DEPTH.desc,
    "hdr": TargetDesc(4, "f2"),  # linear HDR radiance
    "ldr": TargetDesc(4, "f1"),  # tone-mapped, sRGB-encoded
    "light_count": TargetDesc(1, "f2"),
    "debug": TargetDesc(4, "f1"),
    "overlay": TargetDesc(4, "f1"),
}


def view_output(view: str) -> str:
    """The target a view shows."""
    if view == "final":
        return "ldr"
    if view == "gbuffer":
        return "overlay"
    if view in DEBUG_VIEWS:
        return "debug"
    raise KeyError(view)


def standard_passes() -> list[Pass]:
    return [
        GBufferPass(),
        ScreenLightingPass(),
        LightVolumePass(),
        ForwardPass(),
        TonemapPass(),
        LightCountPass(),
        DebugViewPass(),
        GBufferOverlayPass(),
    ]


def plan(scene, settings, size: tuple[int, int] = (1280, 720), passes: list[Pass] | None = None) -> Plan:
    """The frame plan for a scene, settings (whose render.view is the output) and size. No GL."""
    return plan_frame(passes or standard_passes(), SceneTraits.of(scene), settings,
                      view_output(settings.render.view), size, TARGETS)
