"""Screen-space ambient occlusion: the hemisphere and GTAO estimators, the bilateral blur, and
the input pass that brings the ray-traced reference in for the ao_reference / ao_error views.

Targets: `ao` (raw), `ao_blurred`, both one channel at full or half resolution, and at half
resolution `ao_upsampled`, the depth-aware upsample to every pixel. Each AO pass publishes the
name "ao" for the AO it makes, so lighting reads the last of them that runs.

The sky has no AO (1): each AO target is cleared to 1 and its pass draws depth-tested against a
mask of the pixels with geometry (the G-buffer's depth at full resolution, `ao_mask` made by the
SSAO pass at half), so that a frame that is mostly background costs mostly nothing.
"""

from __future__ import annotations

import functools

import moderngl
import numpy as np

from viewer.render.lighting.ao_params import ssao_radius
from viewer.render.graph.fullscreen import DepthMask, draw_fullscreen
from viewer.render.graph.jitter import r2_offset
from viewer.render.graph.framegraph import Pass, Stage
from viewer.render.graph.registry import register_pass
from viewer.render.graph.targets import TargetDesc
from viewer.render.graph.views import View

MAX_KERNEL = 64
NOISE_SEED = 7


def ao_scale(settings, traits) -> float:
    """The AO targets' resolution relative to the frame: ssao.resolution, where auto is half on
    software GL (119 + 72 ms at 1280x720 become about 30 + 18) and full on a GPU."""
    r = settings.ssao.resolution
    return 0.5 if r == "half" or (r == "auto" and traits.software) else 1.0


def ao_target(settings, traits) -> TargetDesc:
    """One channel of AO, at the AO resolution."""
    return TargetDesc(1, "f2", scale=ao_scale(settings, traits))


def gtao_layout(samples: int) -> tuple[int, int]:
    """(slices, steps) with slices x steps x 2 sides ~= samples."""
    # Steps matter more than slices: the 4x4 blur averages 16 slice rotations anyway.
    slices = 1 if samples < 64 else 2
    return slices, max(1, int(round(samples / (2 * slices))))


def hemisphere_kernel(samples: int) -> np.ndarray:
    """(64, 4) kernel: cosine-distributed unit directions about +z (Hammersley points) and radius
    fractions t = sqrt(u) (density 2t; see shaders/ssao_hemisphere.frag), shuffled with a fixed
    seed so that consecutive samples are not neighbours."""
    n = max(int(samples), 1)
    i = np.arange(n)
    u1 = (i + 0.5) / n
    u2 = np.array([int(f"{k:032b}"[::-1], 2) / 2**32 for k in range(n)])  # van der Corput
    r = np.sqrt(u1)
    phi = 2 * np.pi * u2
    dirs = np.stack([r * np.cos(phi), r * np.sin(phi), np.sqrt(1 - u1)], axis=1)
    rng = np.random.default_rng(11)
    radius = np.sqrt(rng.permutation((i + 0.5) / n))
    kernel = np.zeros((MAX_KERNEL, 4), np.float32)
    kernel[:n, :3] = dirs[rng.permutation(n)]
    kernel[:n, 3] = radius
    return kernel


@functools.lru_cache(maxsize=8)
def _kernel_bytes(samples: int) -> bytes:
    return hemisphere_kernel(samples).tobytes()  # the kernel depends on the sample count alone


def noise_texture(ctx: moderngl.Context) -> moderngl.Texture:
    """4x4 rotations and step offsets: each of the 16 values of (i + 0.5) / 16 once per channel."""
    rng = np.random.default_rng(NOISE_SEED)
    r = rng.permutation(16) + 0.5
    g = rng.permutation(16) + 0.5
    data = np.stack([r / 16.0, g / 16.0], axis=1).astype(np.float32).reshape(4, 4, 2)
    tex = ctx.texture((4, 4), 2, data.tobytes(), dtype="f4")
    tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
    return tex


def geometry_mask(frame, full_resolution: bool) -> DepthMask:
    """The depth test that passes where an AO target's texel has geometry (see the docstring)."""
    if full_resolution:
        return DepthMask("depth", frame.camera.depth_farther, frame.camera.depth_clear)
    return DepthMask("ao_mask", "<", 0.5)


def second_layer(settings) -> bool:
    """Whether GTAO marches the second depth layer too (viewer/render/passes/second_layer.py)."""
    return settings.ssao.layers >= 2 and settings.ssao.method == "gtao"


def guard_band(settings) -> bool:
    """Whether GTAO reads the guard band's depth (viewer/render/passes/ao_guard.py)."""
    return settings.ssao.guard_band > 0.0 and settings.ssao.method == "gtao"


def masked_draw(frame, shader, output: str, full_resolution: bool, **kw) -> None:
    """Clear `output` to 1 (no occlusion), then draw `shader` into it only where there is geometry."""
    mask = geometry_mask(frame, full_resolution)
    frame.pool.framebuffer((output,)).clear(1.0, 1.0, 1.0, 1.0)
    draw_fullscreen(frame, shader, fbo=frame.pool.framebuffer((output,), mask.target), mask=mask, **kw)


def _full(frame) -> bool:
    return ao_scale(frame.settings, frame.plan.traits) == 1.0


def frame_offset(index: int) -> tuple[float, float]:
    """The noise's shift for frame `index` of a sequence (refinement, TAA): the R2 sequence
    (Roberts 2018), so that the frames of a still image turn the slices and steps to new, evenly
    spread offsets, and their average integrates AO over more directions than one frame has."""
    return r2_offset(index)


def _ao_uniforms(frame) -> dict:
    return {"u_radius": ssao_radius(frame.scene, frame.settings), "u_scale": ao_scale(frame.settings, frame.plan.traits),
            "u_power": float(frame.settings.ssao.power)}


@register_pass
class SSAOPass(Pass):
    name = "ssao"
    summary = "screen-space AO from depth and normals"
    order = Stage.AO
    views = (View("ao", "raw screen-space AO, before the blur", "ao", "MODE_GREY"),)

    def __init__(self):
        self.noise: moderngl.Texture | None = None

    def targets(self, settings, traits):
        mask = TargetDesc(1, "f4", depth=True, scale=ao_scale(settings, traits))
        return {"ao": ao_target(settings, traits), "ao_mask": mask}

    def io(self, settings):
        # The mask is made at half resolution only; at full the G-buffer's depth serves.
        second = ("vdepth2",) if second_layer(settings) else ()
        guard = ("vdepth_guard",) if guard_band(settings) else ()
        return ("vdepth", "normal", "depth") + second + guard, ("ao", "ao_mask")

    def optional_writes(self, settings):
        return ("ao_mask",) if settings.ssao.resolution == "full" else ()

    def publish(self, settings):
        return {"ao": "ao"}

    def disabled(self, settings):
        if not settings.ssao.enabled:
            return "ssao.enabled = false"
        if settings.lighting.technique == "forward":
            return "lighting.technique = forward has no G-buffer to sample"
        return None

    def not_needed(self, traits, settings):
        if settings.ssao.intensity <= 0.0:
            return "ssao.intensity = 0"
        if settings.ssao.baked and traits.bakeable:
            return "no mesh of the scene ever moves and ssao.baked is on: its AO is baked (baked_ao)"
        return "the scene has no triangles" if traits.triangles == 0 else None

    def execute(self, frame) -> None:
        s = frame.settings.ssao
        self.noise = self.noise or noise_texture(frame.ctx)
        if s.method == "gtao":
            shader = "ssao_gtao.frag"
            slices, steps = gtao_layout(s.samples)
            extra = {"u_slices": slices, "u_steps": steps, "u_bias": float(s.bias)}
        else:
            shader = "ssao_hemisphere.frag"
            extra = {"u_kernel": _kernel_bytes(int(s.samples)), "u_samples": min(int(s.samples), MAX_KERNEL),
                     "u_bias": float(s.bias)}
        full = _full(frame)
        if not full:
            draw_fullscreen(frame, "ssao_mask.frag", write_depth="ao_mask", uniforms=_ao_uniforms(frame))
        inputs = {"u_noise": self.noise}
        shader_defines = {}
        if second_layer(frame.settings):
            shader_defines["SECOND_LAYER"] = 1
            inputs["u_vdepth2"] = "vdepth2"
        if guard_band(frame.settings) and "ao_guard" in frame.resources:
            shader_defines["GUARD_BAND"] = 1
            inputs["u_vdepth_guard"] = "vdepth_guard"
            extra["u_guard_margin"] = frame.resources["ao_guard"]
        extra["u_frame_offset"] = frame_offset(frame.sample_index)
        masked_draw(frame, shader, "ao", full, inputs=inputs, uniforms={**extra, **_ao_uniforms(frame)},
                    defines=shader_defines)

    def release(self) -> None:
        if self.noise is not None:
            self.noise.release()
            self.noise = None


@register_pass
class SSAOBlurPass(Pass):
    name = "ssao_blur"
    summary = "depth- and normal-aware 4x4 blur of the raw AO"
    order = Stage.AO + 10
    views = (View("ao_blurred", "AO after the depth- and normal-aware blur", "ao_blurred", "MODE_GREY", overlay_slot=9),)

    def targets(self, settings, traits):
        return {"ao_blur_tmp": ao_target(settings, traits), "ao_blurred": ao_target(settings, traits)}

    def io(self, settings):
        return ("ao", "vdepth", "normal", "ao_mask", "depth"), ("ao_blurred", "ao_blur_tmp")

    def publish(self, settings):
        return {"ao": "ao_blurred"}

    def disabled(self, settings):
        return SSAOPass.disabled(self, settings) or (None if settings.ssao.blur else "ssao.blur = false")

    def not_needed(self, traits, settings):
        return SSAOPass.not_needed(self, traits, settings)  # no AO to blur

    def execute(self, frame) -> None:
        size = frame.pool.texture("ao").size
        for src, dst, direction in (("ao", "ao_blur_tmp", (1, 0)), ("ao_blur_tmp", "ao_blurred", (0, 1))):
            masked_draw(frame, "ssao_blur.frag", dst, _full(frame), inputs={"u_ao": src},
                        uniforms={**_ao_uniforms(frame), "u_ao_size": size, "u_direction": direction})


@register_pass
class AOUpsamplePass(Pass):
    name = "ao_upsample"
    summary = "depth-aware upsample of the half-resolution AO to every pixel"
    order = Stage.AO + 15
    views = (View("ao_upsampled", "the AO lighting uses: half-resolution AO upsampled to every pixel", "ao_upsampled",
                  "MODE_GREY"),)

    def targets(self, settings, traits):
        return {"ao_upsampled": TargetDesc(1, "f2")}

    def io(self, settings):
        return ("@ao", "vdepth", "normal", "depth"), ("ao_upsampled",)

    def publish(self, settings):
        return {"ao": "ao_upsampled"}

    def disabled(self, settings):
        return SSAOPass.disabled(self, settings) or (
            "ssao.resolution = full" if settings.ssao.resolution == "full" else None)

    def not_needed(self, traits, settings):
        if ao_scale(settings, traits) == 1.0:
            return "the AO is at full resolution (ssao.resolution = auto on a GPU)"
        return SSAOPass.not_needed(self, traits, settings)

    def execute(self, frame) -> None:
        source = frame.alias("ao")
        masked_draw(frame, "ssao_upsample.frag", "ao_upsampled", True, inputs={"u_ao": source},
                    uniforms={**_ao_uniforms(frame), "u_ao_size": frame.pool.texture(source).size})


@register_pass
class ReferenceAOPass(Pass):
    """Uploads the ray-traced AO that the caller passed in `render(..., inputs={"ao_reference": a})`.
    The renderer cannot compute it (viewer/render never imports viewer/reference); the CLI and
    the app do, and hand it over."""

    name = "ao_reference"
    summary = "upload the ray-traced reference AO given as an input"
    order = Stage.AO + 20
    views = (
        View("ao_reference", "ray-traced AO (the reference), computed on the CPU", "ao_reference", "MODE_GREY",
             needs_input="ao_reference"),
        View("ao_error", "AO that lighting uses minus the reference: red lighter, blue darker", "ao_reference",
             "MODE_AO_ERROR", extra=("@ao",), needs_input="ao_reference"),
    )

    def targets(self, settings, traits):
        return {"ao_reference": TargetDesc(1, "f4")}

    def io(self, settings):
        return (), ("ao_reference",)

    def not_needed(self, traits, settings):
        return None if "ao_reference" in traits.inputs else "no reference AO was given (viewer render computes it for this view)"

    def execute(self, frame) -> None:
        tex = frame.pool.texture("ao_reference")
        if "ao_reference" not in frame.inputs:  # forced on (plan.prune = false) with nothing to show
            tex.write(np.ones(tex.size[::-1], np.float32).tobytes())
            return
        ref = np.asarray(frame.inputs["ao_reference"], dtype=np.float32)
        if ref.shape != (tex.size[1], tex.size[0]):
            raise ValueError(f"ao_reference is {ref.shape}, the frame is {tex.size[1]}x{tex.size[0]}")
        # NaN (no geometry) is stored as 1: the views mask the background themselves.
        tex.write(np.ascontiguousarray(np.nan_to_num(ref, nan=1.0)[::-1]).tobytes())

