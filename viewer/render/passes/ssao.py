"""Screen-space ambient occlusion: the hemisphere and GTAO estimators, the bilateral blur, and
the input pass that brings the ray-traced reference in for the ao_reference / ao_error views.

Targets: `ao` (raw), `ao_blurred`, both one channel at full or half resolution. Lighting reads
`ao_output(settings)`: the blurred AO when blur is on.
"""

from __future__ import annotations

import functools

import moderngl
import numpy as np

from viewer.render.framegraph import Pass
from viewer.render.passes.base import FrameContext, apply, bind_gbuffer

AUTO_RADIUS_FRACTION = 0.04  # of the scene's bounding-box diagonal
MAX_KERNEL = 64
NOISE_SEED = 7


def ssao_radius(scene, settings) -> float:
    """R in world units: the setting, or AUTO_RADIUS_FRACTION of the scene's diagonal."""
    if settings.ssao.radius > 0.0:
        return float(settings.ssao.radius)
    lo, hi = scene.bounds()
    return max(float(np.linalg.norm(hi - lo)) * AUTO_RADIUS_FRACTION, 1e-12)


def ao_output(settings) -> str:
    return "ao_blurred" if settings.ssao.blur else "ao"


# The views that show the ray-traced AO, which the renderer takes as an input (it is slow).
REFERENCE_VIEWS = ("ao_reference", "ao_error")


def ssao_active(settings) -> bool:
    """Whether lighting multiplies by an AO target (the AO passes may still be skipped)."""
    s = settings.ssao
    return s.enabled and settings.lighting.technique != "forward"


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


class SSAOPass(Pass):
    name = "ssao"
    summary = "screen-space AO from depth and normals"

    def __init__(self):
        self.noise: moderngl.Texture | None = None

    def io(self, settings):
        return ("vdepth", "normal"), ("ao",)

    def disabled(self, settings):
        if not settings.ssao.enabled:
            return "ssao.enabled = false"
        if settings.lighting.technique == "forward":
            return "lighting.technique = forward has no G-buffer to sample"
        return None

    def not_needed(self, traits, settings):
        if settings.ssao.intensity <= 0.0:
            return "ssao.intensity = 0"
        return "the scene has no triangles" if traits.triangles == 0 else None

    def execute(self, frame: FrameContext) -> None:
        s = frame.settings.ssao
        self.noise = self.noise or noise_texture(frame.ctx)
        if s.method == "gtao":
            program = frame.shaders.program("fullscreen.vert", "ssao_gtao.frag")
            slices, steps = gtao_layout(s.samples)
            extra = {"u_slices": slices, "u_steps": steps, "u_bias": float(s.bias)}
        else:
            program = frame.shaders.program("fullscreen.vert", "ssao_hemisphere.frag")
            program["u_kernel"].write(_kernel_bytes(int(s.samples)))
            extra = {"u_samples": min(int(s.samples), MAX_KERNEL), "u_bias": float(s.bias)}
        fbo = frame.pool.framebuffer(("ao",))
        fbo.use()
        frame.ctx.disable(moderngl.DEPTH_TEST | moderngl.BLEND | moderngl.CULL_FACE)
        bind_gbuffer(frame, program)
        self.noise.use(0)
        apply(program, frame.camera.uniforms(), extra, {
            "u_noise": 0, "u_radius": ssao_radius(frame.scene, frame.settings), "u_scale": _scale(frame.settings),
        })
        frame.helpers.fullscreen(program)

    def release(self) -> None:
        if self.noise is not None:
            self.noise.release()
            self.noise = None


class SSAOBlurPass(Pass):
    name = "ssao_blur"
    summary = "depth- and normal-aware 4x4 blur of the raw AO"

    def io(self, settings):
        return ("ao", "vdepth", "normal"), ("ao_blurred", "ao_blur_tmp")

    def disabled(self, settings):
        return SSAOPass.disabled(self, settings) or (None if settings.ssao.blur else "ssao.blur = false")

    def not_needed(self, traits, settings):
        return SSAOPass.not_needed(self, traits, settings)  # no AO to blur

    def execute(self, frame: FrameContext) -> None:
        program = frame.shaders.program("fullscreen.vert", "ssao_blur.frag")
        frame.ctx.disable(moderngl.DEPTH_TEST | moderngl.BLEND | moderngl.CULL_FACE)
        bind_gbuffer(frame, program)
        size = frame.pool.texture("ao").size
        apply(program, frame.camera.uniforms(), {"u_radius": ssao_radius(frame.scene, frame.settings),
                                                 "u_scale": _scale(frame.settings), "u_ao": 0, "u_ao_size": size})
        for src, dst, direction in (("ao", "ao_blur_tmp", (1, 0)), ("ao_blur_tmp", "ao_blurred", (0, 1))):
            frame.pool.framebuffer((dst,)).use()
            frame.pool.texture(src).use(0)
            apply(program, {"u_direction": direction})
            frame.helpers.fullscreen(program)


class ReferenceAOPass(Pass):
    """Uploads the ray-traced AO that the caller passed in `render(..., inputs={"ao_reference": a})`.
    The renderer cannot compute it (viewer/render never imports viewer/reference); the CLI and
    the app do, and hand it over."""

    name = "ao_reference"
    summary = "upload the ray-traced reference AO given as an input"

    def io(self, settings):
        return (), ("ao_reference",)

    def not_needed(self, traits, settings):
        return None if "ao_reference" in traits.inputs else "no reference AO was given (viewer render computes it for this view)"

    def execute(self, frame: FrameContext) -> None:
        tex = frame.pool.texture("ao_reference")
        if "ao_reference" not in frame.inputs:  # forced on (plan.prune = false) with nothing to show
            tex.write(np.ones(tex.size[::-1], np.float32).tobytes())
            return
        ref = np.asarray(frame.inputs["ao_reference"], dtype=np.float32)
        if ref.shape != (tex.size[1], tex.size[0]):
            raise ValueError(f"ao_reference is {ref.shape}, the frame is {tex.size[1]}x{tex.size[0]}")
        # NaN (no geometry) is stored as 1: the views mask the background themselves.
        tex.write(np.ascontiguousarray(np.nan_to_num(ref, nan=1.0)[::-1]).tobytes())


def _scale(settings) -> float:
    return 0.5 if settings.ssao.resolution == "half" else 1.0
