"""The few GL calls moderngl does not wrap, made through ctypes on libGL (GLVND dispatches them
to whichever context is current, EGL or GLX): glClipControl for reversed-Z, glTexImage2D to give
a depth texture a 32-bit float format, glTexParameteri for the wrap modes moderngl lacks, and glIs*
for the object census."""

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
