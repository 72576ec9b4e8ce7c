"""The standard passes in execution order, the targets they use, and what each view shows."""

from __future__ import annotations

import dataclasses

from viewer.render import gbuffer
from viewer.render.framegraph import Pass, Plan, SceneTraits, plan_frame
from viewer.render.passes.antialias import AntialiasPass, EdgeMaskPass, aa_output
from viewer.render.passes.bloom import BloomPass
from viewer.render.passes.motion_blur import MotionBlurPass
from viewer.render.passes.debug_views import DEBUG_VIEWS, DebugViewPass, GBufferOverlayPass
from viewer.render.passes.forward import ForwardPass
from viewer.render.passes.geometry import GBufferPass
from viewer.render.passes.light_volumes import LightCountPass, LightVolumePass
from viewer.render.passes.screen_lighting import ScreenLightingPass
from viewer.render.passes.ssao import ReferenceAOPass, SSAOBlurPass, SSAOPass
from viewer.render.passes.tiled import LightTilesPass, TileBins, TiledShadingPass
from viewer.render.passes.tonemap import TonemapPass
from viewer.render.passes.transparent import TransparentPass
from viewer.render.targets import TargetDesc

# Every target a pass may name. AO targets follow ssao.resolution, see descriptors().
TARGETS: dict[str, TargetDesc] = {
    **{t.name: t.desc for t in gbuffer.GBUFFER},
    "depth": gbuffer.DEPTH.desc,
    # Linear HDR radiance, in float32: additive blending of many bright lights would overflow fp16
    # to Inf, and dim scenes (1e-6) would fall into its subnormals (see viewer bench stability).
    "hdr": TargetDesc(4, "f4"),
    "ldr": TargetDesc(4, "f1"),  # tone-mapped, sRGB-encoded
    "light_count": TargetDesc(1, "f2"),
    "tile_count": TargetDesc(1, "f4", tile=16),  # lights per 16 x 16 tile
    "ao": TargetDesc(1, "f2"),
    "ao_blur_tmp": TargetDesc(1, "f2"),
    "ao_blurred": TargetDesc(1, "f2"),
    "ao_reference": TargetDesc(1, "f4"),
    "hdr_temp": TargetDesc(4, "f4"),  # as hdr: motion blur copies back into it
    "mb_tiles": TargetDesc(2, "f2", tile=16),
    "mb_neighbor": TargetDesc(2, "f2", tile=16),
    **{f"bloom_{k}": TargetDesc(4, "f2", scale=0.5 ** (k + 1)) for k in range(10)},
    "ldr_aa": TargetDesc(4, "f1"),
    "aa_edges": TargetDesc(1, "f1"),
    "debug": TargetDesc(4, "f1"),
    "overlay": TargetDesc(4, "f1"),
}
HALF_RES_WITH_SSAO = ("ao", "ao_blur_tmp", "ao_blurred")


def descriptors(settings) -> dict[str, TargetDesc]:
    """TARGETS with the resolution and the depth format that the settings ask for."""
    out = {**TARGETS, "depth": gbuffer.depth_desc(settings)}
    if settings.ssao.resolution == "half":
        out.update({n: dataclasses.replace(TARGETS[n], scale=0.5) for n in HALF_RES_WITH_SSAO})
    return out


def view_output(view: str, settings=None) -> str:
    """The target a view shows."""
    if view == "final":
        return aa_output(settings) if settings is not None else "ldr"
    if view == "gbuffer":
        return "overlay"
    if view in DEBUG_VIEWS:
        return "debug"
    raise KeyError(view)


def standard_passes() -> list[Pass]:
    bins = TileBins()
    return [
        GBufferPass(),
        SSAOPass(),
        SSAOBlurPass(),
        ReferenceAOPass(),
        ScreenLightingPass(),
        LightVolumePass(),
        LightTilesPass(bins),
        TiledShadingPass(bins),
        ForwardPass(),
        TransparentPass(bins),
        MotionBlurPass(),
        BloomPass(),
        TonemapPass(),
        EdgeMaskPass(),
        AntialiasPass(),
        LightCountPass(),
        DebugViewPass(),
        GBufferOverlayPass(),
    ]


def plan(scene, settings, size: tuple[int, int] = (1280, 720), passes: list[Pass] | None = None, inputs=()) -> Plan:
    """The frame plan for a scene, settings (whose render.view is the output) and size. No GL."""
    return plan_frame(passes or standard_passes(), SceneTraits.of(scene, inputs), settings,
                      view_output(settings.render.view, settings), size, descriptors(settings))
