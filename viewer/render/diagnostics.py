"""A census of live GL objects, asked of the driver itself (glIs*), independent of our own
bookkeeping: the leak tests and the soak benchmark count with it."""

from __future__ import annotations

import ctypes
import ctypes.util

_KINDS = ("Texture", "Buffer", "Framebuffer", "VertexArray", "Program", "Query", "Renderbuffer", "Sampler")
_lib = None


def _gl():
    global _lib
    if _lib is None:
        name = ctypes.util.find_library("OpenGL") or ctypes.util.find_library("GL") or "libGL.so.1"
        lib = ctypes.CDLL(name)
        for kind in _KINDS:
            fn = getattr(lib, f"glIs{kind}")
            fn.restype = ctypes.c_ubyte
            fn.argtypes = [ctypes.c_uint]
        _lib = lib
    return _lib


def gl_object_counts(ctx, limit: int = 1 << 16) -> dict[str, int]:
    """Live objects of each kind in the current context (names 1..n, scanned while any are found
    in the last 1024 names). `ctx` must be current."""
    lib = _gl()
    counts = {}
    for kind in _KINDS:
        fn = getattr(lib, f"glIs{kind}")
        live, last, name = 0, 0, 1
        while name <= limit and name - last <= 1024:
            if fn(name):
                live += 1
                last = name
            name += 1
        counts[kind.lower()] = live
    return counts
