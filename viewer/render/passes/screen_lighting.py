"""The screen-filling lighting pass: environment light, directional light, emission and background
(shaders/screen_lighting.frag); point and spot lights are added on top by the punctual passes.

Each term is compiled in only when the settings enable it and the scene has it (Pass.terms):
a scene without directional lights runs a shader without the directional loop. The background
is a clear, and the shader runs only where the G-buffer has geometry: a depth test against the
G-buffer's depth, the one mask that saves work on software GL."""

from __future__ import annotations

import numpy as np

from viewer.render import gbuffer

from viewer.render.lighting import lighting_inputs
from viewer.render.graph.framegraph import DISABLED, NOT_NEEDED, Pass, Stage
from viewer.render.graph.fullscreen import DepthMask, draw_fullscreen
from viewer.render.graph.registry import register_pass
from viewer.render.graph.targets import TargetDesc
from viewer.render.passes import feature_split

GBUFFER_READS = ("albedo", "normal", "material", "emissive", "vdepth")
# Linear HDR radiance, in float32: additive blending of many bright lights would overflow fp16
# to Inf, and dim scenes (1e-6) would fall into its subnormals (see viewer bench stability).
HDR = TargetDesc(4, "f4")
SPLIT_WHY = ("in two programs, split by the G-buffer's stencil bit: the material extensions' on the pixels "
             "of materials that have them, the core one elsewhere (materials.feature_mask)")


@register_pass
class ScreenLightingPass(Pass):
    name = "screen_lighting"
    summary = "ambient (times AO), directional light and emission for every covered pixel"
    order = Stage.LIGHTING

    def targets(self, settings, traits):
        return {"hdr": HDR}

    def io(self, settings):
        return GBUFFER_READS + ("@ao", "@environment", "@shadow_map", "depth"), ("hdr",)

    def traits_io(self, traits, settings):
        return gbuffer.feature_targets(traits.material_features), ()

    def why_runs(self, traits, settings):
        return SPLIT_WHY if gbuffer.splits_by_feature(settings, traits) else None

    def disabled(self, settings):
        t = settings.lighting.technique
        return f"lighting.technique = {t} shades everything in its own pass" if t == "forward" else None

    def terms(self, traits, settings):
        light = settings.lighting
        return {
            "ambient": (DISABLED, "lighting.ambient = false") if not light.ambient
            else (NOT_NEEDED, "the environment is black") if traits.ambient_radiance <= 0 else None,
            "directional": (DISABLED, "lighting.directional = false") if not light.directional
            else (NOT_NEEDED, "the scene has no directional light") if traits.directional_lights == 0 else None,
            "emission": None if traits.emissive else (NOT_NEEDED, "no material is emissive"),
            "background": (DISABLED, "lighting.environment_background = false") if not light.environment_background
            else None if traits.environment_map else (NOT_NEEDED, "the environment is uniform: the clear colour is it"),
        }

    def execute(self, frame) -> None:
        on = frame.terms_on(self.name)
        defines = {t.upper(): 1 for t in on} | frame.lighting.defines(frame)
        background = tuple(float(c) for c in frame.settings.render.background)
        if frame.settings.lighting.environment_background and frame.environment is not None and frame.environment.uniform:
            background = tuple(float(c) for c in lighting_inputs.light_uniforms(frame)["u_ambient"])
        # The background as the shader would write it: finite_clamp to [0, hdr_clamp].
        clear = np.clip(np.nan_to_num(np.asarray(background, np.float32), nan=0.0), 0.0, np.float32(frame.settings.lighting.hdr_clamp))
        frame.pool.framebuffer(("hdr",)).clear(*(float(c) for c in clear), 1.0)  # colour only: keep the depth
        if frame.pool.has("depth"):
            fbo = frame.pool.framebuffer(("hdr",), "depth")
            mask = DepthMask("depth", frame.camera.depth_farther, frame.camera.depth_clear)  # in front of the clear: geometry
        else:  # no G-buffer (a scene without triangles): the shader finds no geometry anywhere
            fbo, mask = frame.pool.framebuffer(("hdr",)), None
        for draw_defines, stencil in feature_split.lighting_draws(frame, defines):
            with feature_split.stencil_equal(stencil):
                draw_fullscreen(frame, "screen_lighting.frag", defines=draw_defines, fbo=fbo, mask=mask,
                                uniforms={"u_background": background},
                                binder_hook=lambda binder: frame.lighting.bind(frame, binder))
        if "background" in on and mask is not None and lighting_inputs.environment_map(frame):
            self._draw_background(frame, fbo)

    @staticmethod
    def _draw_background(frame, fbo) -> None:
        """The environment on the pixels the G-buffer left at the clear depth."""
        light = frame.settings.lighting
        source = frame.pool.texture("env_source")
        pixel_angle = 2.0 / (frame.camera.proj_params[1] * frame.size[1])  # radians a pixel spans at the centre
        lod = max(float(np.log2(max(source.size[0] / (2.0 * np.pi) * pixel_angle, 1e-9))), 0.0)
        env = frame.lighting.environment_uniforms(frame)
        draw_fullscreen(frame, "environment_background.frag", fbo=fbo,
                        mask=DepthMask("depth", "==", frame.camera.depth_clear),
                        inputs={"u_env_source": source, "u_env_specular": frame.pool.texture("env_specular")},
                        uniforms={"u_lod": lod, "u_blur_lod": float(light.environment_blur) * env["u_env_max_lod"],
                                  "u_env_scale": env["u_env_scale"], "u_env_rotation": env["u_env_rotation"],
                                  "u_hdr_clamp": float(light.hdr_clamp)})
