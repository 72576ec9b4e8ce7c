"""The few GL calls moderngl does not wrap, made through ctypes on libGL (GLVND dispatches them
to whichever context is current, EGL or GLX): glClipControl for reversed-Z, glTexImage2D to give
a depth texture a 32-bit float format (or a packed depth-stencil one), glTexParameteri for the wrap
modes moderngl lacks, the stencil state (the feature mask), and glIs* for the object census."""

from __future__ import annotations

import ctypes
import ctypes.util

GL_TEXTURE_2D = 0x0DE1
GL_DEPTH_COMPONENT = 0x1902
GL_FLOAT = 0x1406
GL_DEPTH_COMPONENT32F = 0x8CAC
GL_LOWER_LEFT = 0x8CA1
GL_NEGATIVE_ONE_TO_ONE = 0x935E
GL_ZERO_TO_ONE = 0x935F

_lib = None


def libgl():
    global _lib
    if _lib is None:
        name = ctypes.util.find_library("GL") or ctypes.util.find_library("OpenGL") or "libGL.so.1"
        _lib = ctypes.CDLL(name)
    return _lib


def has_clip_control(ctx) -> bool:
    """glClipControl is core in GL 4.5 and an extension before."""
    try:
        return ctx.version_code >= 450 or "GL_ARB_clip_control" in ctx.extensions
    except Exception:  # a context that cannot say
        return False


def clip_control(zero_to_one: bool) -> None:
    """Clip-space depth in [0, w] (reversed-Z needs it: no precision is lost mapping [-1, 1] to
    the [0, 1] depth range) or GL's default [-w, w]."""
    fn = libgl().glClipControl
    fn.argtypes = [ctypes.c_uint, ctypes.c_uint]
    fn(GL_LOWER_LEFT, GL_ZERO_TO_ONE if zero_to_one else GL_NEGATIVE_ONE_TO_ONE)


def make_depth_float32(texture) -> None:
    """Re-specify a moderngl depth texture (DEPTH_COMPONENT24) as DEPTH_COMPONENT32F, same size.
    Its parameters (filter, compare mode) are object state and survive."""
    texture.use(0)
    fn = libgl().glTexImage2D
    fn.argtypes = [ctypes.c_uint, ctypes.c_int, ctypes.c_int, ctypes.c_int, ctypes.c_int, ctypes.c_int,
                   ctypes.c_uint, ctypes.c_uint, ctypes.c_void_p]
    w, h = texture.size
    fn(GL_TEXTURE_2D, 0, GL_DEPTH_COMPONENT32F, w, h, 0, GL_DEPTH_COMPONENT, GL_FLOAT, None)


GL_TEXTURE_WRAP_S = 0x2802
GL_TEXTURE_WRAP_T = 0x2803


def texture_wrap(texture, wrap_s: int, wrap_t: int) -> None:
    """Set a texture's wrap modes by GL enum: moderngl's repeat_x/repeat_y know REPEAT and
    CLAMP_TO_EDGE only, and glTF also has MIRRORED_REPEAT."""
    texture.use(0)
    fn = libgl().glTexParameteri
    fn.argtypes = [ctypes.c_uint, ctypes.c_uint, ctypes.c_int]
    fn(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, int(wrap_s))
    fn(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, int(wrap_t))


# ---- stencil (moderngl has no stencil API) -------------------------------------------------
GL_FRAMEBUFFER = 0x8D40
GL_DEPTH_STENCIL_ATTACHMENT = 0x821A
GL_DEPTH_STENCIL = 0x84F9
GL_DEPTH24_STENCIL8 = 0x88F0
GL_DEPTH32F_STENCIL8 = 0x8CAD
GL_UNSIGNED_INT_24_8 = 0x84FA
GL_FLOAT_32_UNSIGNED_INT_24_8_REV = 0x8DAD
GL_STENCIL_TEST = 0x0B90
GL_STENCIL_BUFFER_BIT = 0x0400
GL_ALWAYS, GL_EQUAL = 0x0207, 0x0202
GL_KEEP, GL_REPLACE = 0x1E00, 0x1E01


def _fn(name: str, *argtypes):
    fn = getattr(libgl(), name)
    fn.argtypes = list(argtypes)
    return fn


def make_depth_stencil(texture, float32: bool) -> None:
    """Re-specify a moderngl depth texture as a packed depth-stencil one, same size: the depth
    reads and samples as before, and 8 stencil bits come with it."""
    texture.use(0)
    w, h = texture.size
    u, i = ctypes.c_uint, ctypes.c_int
    fmt, kind = (GL_DEPTH32F_STENCIL8, GL_FLOAT_32_UNSIGNED_INT_24_8_REV) if float32 else (GL_DEPTH24_STENCIL8, GL_UNSIGNED_INT_24_8)
    _fn("glTexImage2D", u, i, i, i, i, i, u, u, ctypes.c_void_p)(GL_TEXTURE_2D, 0, fmt, w, h, 0, GL_DEPTH_STENCIL, kind, None)


def attach_depth_stencil(fbo, texture) -> None:
    """Attach `texture` (already fbo's depth attachment, as moderngl made it) as its stencil too.
    Leaves fbo bound, through moderngl, so that moderngl's idea of the bound framebuffer holds."""
    fbo.use()
    u = ctypes.c_uint
    _fn("glFramebufferTexture2D", u, u, u, u, ctypes.c_int)(GL_FRAMEBUFFER, GL_DEPTH_STENCIL_ATTACHMENT, GL_TEXTURE_2D,
                                                            texture.glo, 0)


def clear_stencil(fbo, value: int = 0) -> None:
    fbo.use()
    _fn("glStencilMask", ctypes.c_uint)(0xFF)
    _fn("glClearStencil", ctypes.c_int)(value)
    _fn("glClear", ctypes.c_uint)(GL_STENCIL_BUFFER_BIT)


def stencil_write(ref: int) -> None:
    """Stencil test on, always passing; where the depth test passes, write `ref`."""
    u = ctypes.c_uint
    _fn("glEnable", u)(GL_STENCIL_TEST)
    _fn("glStencilMask", u)(0xFF)
    _fn("glStencilFunc", u, ctypes.c_int, u)(GL_ALWAYS, ref, 0xFF)
    _fn("glStencilOp", u, u, u)(GL_KEEP, GL_KEEP, GL_REPLACE)


def stencil_equal(ref: int) -> None:
    """Stencil test on: only pixels whose stencil is `ref` are drawn (and shaded: the test is
    early, as the depth test is); the stencil is left as it is."""
    u = ctypes.c_uint
    _fn("glEnable", u)(GL_STENCIL_TEST)
    _fn("glStencilMask", u)(0)
    _fn("glStencilFunc", u, ctypes.c_int, u)(GL_EQUAL, ref, 0xFF)
    _fn("glStencilOp", u, u, u)(GL_KEEP, GL_KEEP, GL_KEEP)


def stencil_off() -> None:
    _fn("glStencilMask", ctypes.c_uint)(0xFF)
    _fn("glDisable", ctypes.c_uint)(GL_STENCIL_TEST)


def read_stencil(fbo, size: tuple[int, int]):
    """The stencil values of a framebuffer that attaches a depth-stencil target, (H, W) uint8,
    row 0 = the bottom row, as GL stores it (for tests and the debug view)."""
    import numpy as np

    fbo.use()
    w, h = size
    out = np.zeros((h, w), np.uint8)
    u, i = ctypes.c_uint, ctypes.c_int
    _fn("glPixelStorei", u, i)(0x0D05, 1)  # GL_PACK_ALIGNMENT
    _fn("glReadPixels", i, i, i, i, u, u, ctypes.c_void_p)(0, 0, w, h, 0x1901, 0x1401, out.ctypes.data)  # STENCIL_INDEX, UNSIGNED_BYTE
    return out
