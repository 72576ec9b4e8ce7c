"""A census of live GL objects, asked of the driver itself (glIs*), independent of our own
bookkeeping: the leak tests and the soak benchmark count with it."""

from __future__ import annotations

import ctypes

from viewer.render.gpu.gl_raw import libgl

_KINDS = ("Texture", "Buffer", "Framebuffer", "VertexArray", "Program", "Query", "Renderbuffer", "Sampler")


def _gl():
    lib = libgl()
    for kind in _KINDS:
        fn = getattr(lib, f"glIs{kind}")
        fn.restype = ctypes.c_ubyte
        fn.argtypes = [ctypes.c_uint]
    return lib


def _upper_bounds(ctx) -> dict[str, int]:
    """The driver hands out names in increasing order: a fresh object of each kind is beyond every
    live one. (Queries, renderbuffers and samplers are not made by the viewer: a fixed bound.)"""
    tex = ctx.texture((1, 1), 4)
    buf = ctx.buffer(reserve=4)
    fbo = ctx.framebuffer([tex])
    prog = ctx.program(vertex_shader="#version 330 core\nvoid main() { gl_Position = vec4(0.0); }")
    vao = ctx.vertex_array(prog, [])
    bounds = {"texture": tex.glo, "buffer": buf.glo, "framebuffer": fbo.glo, "vertexarray": vao.glo,
              "program": prog.glo, "query": 4096, "renderbuffer": 4096, "sampler": 4096}
    for obj in (vao, prog, fbo, buf, tex):
        obj.release()
    return bounds


def gl_object_counts(ctx) -> dict[str, int]:
    """Live objects of each kind in `ctx` (which must be current), by asking glIs* of every name
    below a freshly generated one."""
    lib = _gl()
    bounds = _upper_bounds(ctx)
    counts = {}
    for kind in _KINDS:
        fn = getattr(lib, f"glIs{kind}")
        counts[kind.lower()] = sum(1 for name in range(1, bounds[kind.lower()]) if fn(name))
    return counts
