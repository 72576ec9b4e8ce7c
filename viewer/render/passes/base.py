"""What every pass's `execute` receives, and the small helpers passes share."""

from __future__ import annotations

from dataclasses import dataclass, field

import moderngl
import numpy as np

from viewer.render import gbuffer
from viewer.render.camera import FrameCamera
from viewer.render.gpu_scene import GpuScene, set_uniforms
from viewer.render.shaders import ShaderLibrary
from viewer.render.targets import TargetPool

# Texture units 0-4 belong to materials; G-buffer reads start here.
GBUFFER_UNIT0 = 8


@dataclass
class FrameContext:
    ctx: moderngl.Context
    shaders: ShaderLibrary
    pool: TargetPool
    gpu: GpuScene
    camera: FrameCamera
    settings: object
    light_records: np.ndarray  # (K, 16) float32, camera-relative, frustum-culled
    matrices: list  # world matrix per scene instance at this time
    time: float
    size: tuple[int, int]
    helpers: "PassHelpers"
    inputs: dict = field(default_factory=dict)
    directional: list = field(default_factory=list)  # directional lights at this time
    motion: "MotionState | None" = None
    live: set = field(default_factory=set)  # the targets this frame's plan keeps alive
    stats: dict = field(default_factory=dict)
    plan: object = None  # the frame's framegraph.Plan

    def terms_on(self, pass_name: str) -> tuple[str, ...]:
        """The optional terms the plan keeps for a pass (Pass.terms)."""
        return self.plan.step(pass_name).terms_on if self.plan is not None else ()

    @property
    def scene(self):
        return self.gpu.scene


@dataclass
class MotionState:
    """The previous frame, as the velocity target needs it: the previous camera's clip matrix
    relative to the current camera position, and each instance's previous world matrix."""

    previous_view_proj_rel: np.ndarray
    previous_matrices: list
    camera_moved: bool


class PassHelpers:
    """GL objects shared by passes of one renderer: empty VAOs for full-screen draws and
    fallback textures for optional inputs that no running pass produced."""

    def __init__(self, ctx: moderngl.Context):
        self.ctx = ctx
        self._vaos: dict[int, moderngl.VertexArray] = {}
        self.black = ctx.texture((1, 1), 4, np.zeros(4, np.float32).tobytes(), dtype="f4")
        self.white = ctx.texture((1, 1), 4, np.ones(4, np.float32).tobytes(), dtype="f4")
        for t in (self.black, self.white):
            t.filter = (moderngl.NEAREST, moderngl.NEAREST)

    def fullscreen(self, program: moderngl.Program) -> None:
        vao = self._vaos.get(program.glo)
        if vao is None:
            vao = self._vaos[program.glo] = self.ctx.vertex_array(program, [])
        vao.render(moderngl.TRIANGLES, vertices=3)

    def release(self) -> None:
        for vao in self._vaos.values():
            vao.release()
        self._vaos.clear()
        self.black.release()
        self.white.release()


def bind_gbuffer(frame: FrameContext, program: moderngl.Program, names=None) -> None:
    """Bind G-buffer targets to the `gb_<name>_tex` samplers the program uses."""
    for i, t in enumerate(gbuffer.GBUFFER):
        sampler = f"gb_{t.name}_tex"
        if sampler not in program or (names is not None and t.name not in names):
            continue
        tex = target_or(frame, t.name)
        tex.use(GBUFFER_UNIT0 + i)
        program[sampler].value = GBUFFER_UNIT0 + i


def target_or(frame: FrameContext, name: str, fallback: str = "black") -> moderngl.Texture:
    """A target of this frame, or a 1x1 stand-in when no running pass produced it."""
    return frame.pool.texture(name) if frame.pool.has(name) else getattr(frame.helpers, fallback)


AO_UNIT = 15


def bind_ao(frame: FrameContext, program: moderngl.Program, applies: bool) -> None:
    """The AO that lighting uses on `u_ao` (1 where AO is off or not computed), linear filtered so
    that a half-resolution AO reads smoothly."""
    from viewer.render.passes.ssao import ao_output, ssao_active

    tex = target_or(frame, ao_output(frame.settings), "white") if (applies and ssao_active(frame.settings)) else frame.helpers.white
    tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
    tex.use(AO_UNIT)
    apply(program, {"u_ao": AO_UNIT, "u_ao_strength": float(frame.settings.ssao.intensity)})


def light_uniforms(frame: FrameContext) -> dict:
    """Ambient, directional lights and the HDR clamp, for common/lights.glsl."""
    s = frame.settings.lighting
    scene = frame.scene
    dirs = [l for l in frame.directional if l.intensity > 0][:8]
    scale = s.intensity_scale
    direction = [tuple(np.asarray(l.direction, float) / max(np.linalg.norm(l.direction), 1e-30)) for l in dirs]
    radiance = [tuple(np.asarray(l.color, float) * l.intensity * scale) for l in dirs]
    pad = 8 - len(dirs)
    return {
        "u_dir_count": len(dirs),
        "u_dir_direction": direction + [(0.0, -1.0, 0.0)] * pad,
        "u_dir_radiance": radiance + [(0.0, 0.0, 0.0)] * pad,
        "u_ambient": tuple(np.asarray(scene.ambient_color, float) * scene.ambient_intensity * scale),
        "u_hdr_clamp": float(s.hdr_clamp),
        "u_use_ambient": bool(s.ambient),
        "u_use_directional": bool(s.directional),
    }


def grow_buffer(ctx: moderngl.Context, buffer: moderngl.Buffer | None, size: int, minimum: int = 64) -> moderngl.Buffer:
    """`buffer` if it holds `size` bytes, else a new one (the old one released): grown, never shrunk."""
    if buffer is None or buffer.size < size:
        if buffer is not None:
            buffer.release()
        buffer = ctx.buffer(reserve=max(size, minimum))
    return buffer


def upload_records(ctx: moderngl.Context, buffer: moderngl.Buffer | None, records: np.ndarray) -> moderngl.Buffer:
    """Light records into a storage buffer (see grow_buffer); returns the buffer."""
    data = np.ascontiguousarray(records if len(records) else np.zeros((1, 16), np.float32)).tobytes()
    buffer = grow_buffer(ctx, buffer, len(data), 4096)
    buffer.write(data)
    return buffer


def apply(program: moderngl.Program, *dicts: dict) -> None:
    for d in dicts:
        set_uniforms(program, d)
