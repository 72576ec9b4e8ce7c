"""Full-screen passes: one triangle over the target, its inputs, outputs, uniforms and GL state.

`draw_fullscreen` is the one helper every screen pass draws with: it compiles (or finds) the
program, binds the named inputs to samplers on units it numbers (bindings.SamplerBinder), binds
the G-buffer targets the shader samples, sets the camera's and the pass's uniforms, sets the GL
state the draw needs (blending, an optional depth-tested mask) and puts it back. `FullscreenPass`
is a Pass whose execute is one such draw; subclasses say which shader, inputs, output and
uniforms.

Masks: on software GL (llvmpipe) a branch or `discard` in the shader saves nothing, but the early
depth test skips the fragment shader. A `DepthMask` draws the triangle at a chosen depth against
a depth target with a depth function, so that only pixels whose stored depth passes are shaded.
"""

from __future__ import annotations

from dataclasses import dataclass

import moderngl
import numpy as np

from viewer.render.gpu.bindings import SamplerBinder
from viewer.render.graph.framegraph import Pass
from viewer.render.gpu.gpu_scene import set_uniforms

VERTEX = "fullscreen.vert"


@dataclass(frozen=True)
class Blend:
    """Blending for a draw: (src, dst) or (src, dst, src_alpha, dst_alpha) factors, added."""

    func: tuple = (moderngl.ONE, moderngl.ONE)
    equation: int = moderngl.FUNC_ADD


ADDITIVE = Blend()


@dataclass(frozen=True)
class DepthMask:
    """Shade only where the depth test of a triangle at window depth `depth` against the depth
    target `target` passes with `func` (a moderngl depth function: '<', '<=', '==', '>', ...)."""

    target: str
    func: str
    depth: float


class ScreenResources:
    """GL objects full-screen draws of one renderer share: an empty VAO per program and 1x1
    stand-in textures (black, white) for inputs that no running pass produced."""

    def __init__(self, ctx: moderngl.Context):
        self.ctx = ctx
        self._vaos: dict[int, moderngl.VertexArray] = {}
        self._fallbacks = {
            "black": ctx.texture((1, 1), 4, np.zeros(4, np.float32).tobytes(), dtype="f4"),
            "white": ctx.texture((1, 1), 4, np.ones(4, np.float32).tobytes(), dtype="f4"),
        }
        for t in self._fallbacks.values():
            t.filter = (moderngl.NEAREST, moderngl.NEAREST)

    def fallback(self, name: str) -> moderngl.Texture:
        return self._fallbacks[name]

    def draw(self, program: moderngl.Program) -> None:
        vao = self._vaos.get(program.glo)
        if vao is None:
            vao = self._vaos[program.glo] = self.ctx.vertex_array(program, [])
        vao.render(moderngl.TRIANGLES, vertices=3)

    def release(self) -> None:
        for vao in self._vaos.values():
            vao.release()
        self._vaos.clear()
        for t in self._fallbacks.values():
            t.release()


def draw_fullscreen(frame, shader: str | moderngl.Program, *, defines: dict | None = None, inputs: dict | None = None,
                    outputs: tuple[str, ...] = (), fbo: moderngl.Framebuffer | None = None, uniforms: dict | None = None,
                    blend: Blend | None = None, mask: DepthMask | None = None, write_depth: str | None = None,
                    viewport: tuple[int, int, int, int] | None = None, binder_hook=None) -> moderngl.Program:
    """One full-screen triangle into `outputs` (target names) or `fbo`; see the module docstring.
    `write_depth` names a depth target that takes the shader's gl_FragDepth (to make a mask).
    `binder_hook(binder)` may bind more (e.g. lighting inputs) before the draw. Returns the program."""
    ctx = frame.ctx
    program = shader if isinstance(shader, moderngl.Program) else frame.shaders.program(VERTEX, shader, defines)
    if fbo is None:
        fbo = frame.pool.framebuffer(tuple(outputs), mask.target if mask else write_depth)
    if mask is not None:
        fbo.depth_mask = False
    fbo.use()
    if viewport is not None:
        ctx.viewport = viewport
    ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE | moderngl.BLEND)
    if blend is not None:
        ctx.enable(moderngl.BLEND)
        ctx.blend_func = blend.func
        ctx.blend_equation = blend.equation
    if mask is not None:
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.depth_func = mask.func
    if write_depth is not None:
        fbo.depth_mask = True
        ctx.enable(moderngl.DEPTH_TEST)  # depth is written only with the test on
        ctx.depth_func = "1"  # always
    binder = SamplerBinder(frame, program).gbuffer().bind_all(inputs or {})
    if binder_hook is not None:
        binder_hook(binder)
    set_uniforms(program, frame.camera.uniforms())
    # The triangle's clip-space z for the mask's window depth: clip control [0, 1] with reversed
    # Z, GL's [-1, 1] otherwise.
    z = 0.0 if mask is None else (mask.depth if frame.camera.reversed_z else 2.0 * mask.depth - 1.0)
    set_uniforms(program, {"u_fullscreen_z": float(z), **(uniforms or {})})
    try:
        frame.screen.draw(program)
    finally:
        binder.restore()
        ctx.disable(moderngl.BLEND | moderngl.DEPTH_TEST)
        if mask is not None or write_depth is not None:
            fbo.depth_mask = True
            ctx.depth_func = frame.camera.depth_nearer
    return program


class FullscreenPass(Pass):
    """A pass that is one full-screen draw. Subclasses set `shader` (a file in shaders/) and
    `output` (a target name), and override `inputs`, `uniforms`, `defines`, `blend`, `mask` or
    `outputs` (more targets than `output`, drawn at once) where they need to. `source` may hold the shader's GLSL inline instead of a file."""

    shader = ""
    output = ""
    source: str | None = None

    def defines(self, frame) -> dict:
        return {}

    def inputs(self, frame) -> dict:
        """sampler name -> target name, texture or bindings.Sampled."""
        return {}

    def uniforms(self, frame) -> dict:
        return {}

    def blend(self, frame) -> Blend | None:
        return None

    def mask(self, frame) -> DepthMask | None:
        return None

    def outputs(self, frame) -> tuple[str, ...]:
        return (self.output,)

    def execute(self, frame) -> None:
        if self.source is not None:
            frame.shaders.register(self.shader, self.source)
        draw_fullscreen(frame, self.shader, defines=self.defines(frame), inputs=self.inputs(frame), outputs=self.outputs(frame),
                        uniforms=self.uniforms(frame), blend=self.blend(frame), mask=self.mask(frame))
