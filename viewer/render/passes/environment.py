"""Image-based lighting, the GPU half: the environment uploaded with its mip chain, its GGX
prefiltered map (shaders/ibl_prefilter.comp), one mip level per roughness step, and its diffuse
irradiance map (shaders/ibl_irradiance.comp).

Both targets are persistent: the pass runs once per environment (its file, or the studio's
size) and the renderer keeps them while `content_key` holds, so a frame pays nothing for them.
A uniform environment (the demos' ambient colour) needs neither: the screen pass shades with
its colour directly. The BRDF table is made on the CPU, in viewer/render/lighting/ibl.py, and bound by
the lighting inputs.
"""

from __future__ import annotations

from time import perf_counter

import moderngl
import numpy as np

from viewer.render.graph.framegraph import Pass, Stage
from viewer.render.gpu.gpu_scene import set_uniforms
from viewer.render.lighting.ibl import SPECULAR_SIZE, level_roughness, prefilter_levels
from viewer.render.graph.registry import register_pass
from viewer.render.graph.targets import TargetDesc
from viewer.scene.environment import solid_angle_mips

IRRADIANCE_SIZE = (32, 32)  # octahedral; irradiance is smooth: bilinear between 32 x 32 texels
IRRADIANCE_SOURCE_WIDTH = 128  # the grid of directions it sums over (128 x 64)
PREFILTER_SAMPLES = 128  # at level 1; each level after has a quarter of the texels and 4x the samples
MAX_PREFILTER_SAMPLES = 2048


def full_mips(size) -> int:
    return int(np.floor(np.log2(max(size[0], size[1])))) + 1  # as GL counts them: down to 1 x 1


def prefilter_samples(level: int) -> int:
    """GGX samples per texel: one for the mirror (level 0), then four times more per level, as
    each has a quarter of the texels: the same work per level, and the wide lobes read mips that
    are not much coarser than the lobe (a coarse mip misplaces a bright softbox)."""
    return 1 if level == 0 else min(PREFILTER_SAMPLES * 4 ** (level - 1), MAX_PREFILTER_SAMPLES)


GL_RGB9_E5 = 0x8C3D


def specular_desc() -> TargetDesc:
    """RGB9_E5: 4 bytes a texel, a 9-bit mantissa per channel under a shared exponent (HDR to
    65408, 0.2 % steps for the largest channel). On llvmpipe a texel's cost follows its bytes:
    a quarter of RGBA32F's, on the fetch that every lit pixel makes."""
    return TargetDesc(3, "f4", fixed=SPECULAR_SIZE, mips=prefilter_levels(*SPECULAR_SIZE), persistent=True,
                      internal_format=GL_RGB9_E5, bytes_override=4)


@register_pass
class EnvironmentPass(Pass):
    name = "environment"
    summary = "upload the environment and prefilter it for GGX (once per environment, kept after)"
    order = Stage.LIGHTING - 50

    def targets(self, settings, traits):
        size = tuple(traits.environment_size)
        return {"env_source": TargetDesc(3, "f4", fixed=size, mips=full_mips(size), persistent=True),
                "env_specular": specular_desc(),
                "env_irradiance": TargetDesc(4, "f2", fixed=IRRADIANCE_SIZE, persistent=True)}

    def io(self, settings):
        return (), ("env_source", "env_specular", "env_irradiance")

    def publish(self, settings):
        return {"environment": "env_specular", "environment_source": "env_source", "irradiance": "env_irradiance"}

    def disabled(self, settings):
        return "lighting.ambient = false" if not settings.lighting.ambient else None

    def not_needed(self, traits, settings):
        if not traits.environment_map:
            return "the environment is uniform (the scene's ambient colour): shaded without a map"
        if traits.ambient_radiance <= 0.0:
            return "the environment is black"
        return None

    def why_runs(self, traits, settings):
        w, h = traits.environment_size
        return (f"lighting.environment = {settings.lighting.environment} is a {w}x{h} map: uploaded and prefiltered "
                "once, then kept by every frame while the environment stays the same")

    def content_key(self, frame):
        return frame.environment.key

    def execute(self, frame) -> None:
        t0 = perf_counter()
        env = frame.environment
        source = frame.pool.texture("env_source")
        for level, pixels in enumerate(solid_angle_mips(env.texture_pixels())):
            source.write(pixels.tobytes(), level=level)
        source.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
        source.repeat_x, source.repeat_y = True, False  # u wraps around the horizon; v stops at the poles
        levels = prefilter_levels(*SPECULAR_SIZE)
        # The compute shader writes float32 (an image cannot be RGB9_E5); each level is then
        # packed into the target by the upload.
        out = frame.ctx.texture(SPECULAR_SIZE, 4, dtype="f4")
        out.build_mipmaps(0, levels - 1)
        cs = frame.shaders.compute("ibl_prefilter.comp")
        source.use(0)
        set_uniforms(cs, {"u_source": 0, "u_source_texels": float(source.size[0] * source.size[1])})
        for level in range(levels):
            w, h = max(1, SPECULAR_SIZE[0] >> level), max(1, SPECULAR_SIZE[1] >> level)
            out.bind_to_image(1, read=False, write=True, level=level)
            set_uniforms(cs, {"u_out": 1, "u_out_size": (w, h), "u_roughness": level_roughness(level, levels),
                              "u_samples": prefilter_samples(level),
                              # The mirror level averages the source texels its own texel covers; the
                              # others' lobes are wider than their texels, and the lobe sets the mip.
                              "u_footprint_lod": float(max(np.log2(source.size[0] / w), 0.0)) if level == 0 else 0.0})
            cs.run(-(-w // 8), -(-h // 8), 1)
        frame.ctx.memory_barrier()
        packed = frame.pool.texture("env_specular")
        for level in range(levels):
            w, h = max(1, SPECULAR_SIZE[0] >> level), max(1, SPECULAR_SIZE[1] >> level)
            rgba = np.frombuffer(out.read(level=level), np.float32).reshape(h, w, 4)
            packed.write(np.ascontiguousarray(np.minimum(rgba[..., :3], 65000.0)).tobytes(), level=level)
        out.release()
        packed.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
        packed.repeat_x, packed.repeat_y = True, False
        self._irradiance(frame, source)
        frame.ctx.finish()
        frame.stats["ibl_prefilter_ms"] = (perf_counter() - t0) * 1e3

    @staticmethod
    def _irradiance(frame, source) -> None:
        """The diffuse irradiance map: a 128 x 64 grid of the source against the cosine of each
        output texel's direction (shaders/ibl_irradiance.comp)."""
        lod = float(np.log2(max(source.size[0] / IRRADIANCE_SOURCE_WIDTH, 1.0)))
        out = frame.pool.texture("env_irradiance")
        cs = frame.shaders.compute("ibl_irradiance.comp")
        source.use(0)
        out.bind_to_image(1, read=False, write=True)
        set_uniforms(cs, {"u_source": 0, "u_out": 1, "u_lod": lod, "u_out_size": IRRADIANCE_SIZE,
                          "u_grid": (IRRADIANCE_SOURCE_WIDTH, IRRADIANCE_SOURCE_WIDTH // 2)})
        cs.run(-(-IRRADIANCE_SIZE[0] // 8), -(-IRRADIANCE_SIZE[1] // 8), 1)
        frame.ctx.memory_barrier()
        out.filter = (moderngl.LINEAR, moderngl.LINEAR)
        out.repeat_x = out.repeat_y = False
