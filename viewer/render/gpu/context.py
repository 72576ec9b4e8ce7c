"""Make an OpenGL context without a window (EGL), with one clear error when none can be had."""

from __future__ import annotations

import moderngl

from viewer.errors import GLSetupError

REQUIRED_GL = 430
_LIVE: list[moderngl.Context] = []  # contexts made here and not released yet, oldest first


def create_headless_context(require: int = REQUIRED_GL) -> moderngl.Context:
    """A standalone GL >= 4.3 core context through EGL (Mesa's llvmpipe on a machine with no GPU).
    Release it with `release_context(ctx)` when done."""
    try:
        ctx = moderngl.create_standalone_context(backend="egl", require=require)
    except Exception as exc:  # moderngl raises plain Exceptions from the loader
        text = " ".join(str(exc).split())[:160]
        raise GLSetupError(
            f"no usable OpenGL {require // 100}.{require // 10 % 10} context through EGL ({text}); "
            "install Mesa's EGL and GL drivers: apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri"
        ) from None
    _LIVE.append(ctx)
    return ctx


def release_context(ctx: moderngl.Context) -> None:
    """Release a context made by create_headless_context and make current again the one that
    was made before it: making a context makes it current, and a caller's own context (a test
    session's, an application's) must keep working after a command ran in the same process."""
    ctx.release()
    if ctx in _LIVE:
        _LIVE.remove(ctx)
    if _LIVE:
        _LIVE[-1].__enter__()


def is_software(ctx: moderngl.Context) -> bool:
    """llvmpipe and friends rasterise on CPU threads: GPU timer queries mean nothing there."""
    renderer = ctx.info.get("GL_RENDERER", "").lower()
    return any(name in renderer for name in ("llvmpipe", "softpipe", "swiftshader", "software"))
