"""Make an OpenGL context without a window (EGL), with one clear error when none can be had."""

from __future__ import annotations

import moderngl

from viewer.errors import GLSetupError

REQUIRED_GL = 430


def create_headless_context(require: int = REQUIRED_GL) -> moderngl.Context:
    """A standalone GL >= 4.3 core context through EGL (Mesa's llvmpipe on a machine with no GPU).
    Release it with `.release()` when done."""
    try:
        return moderngl.create_standalone_context(backend="egl", require=require)
    except Exception as exc:  # moderngl raises plain Exceptions from the loader
        text = " ".join(str(exc).split())[:160]
        raise GLSetupError(
            f"no usable OpenGL {require // 100}.{require // 10 % 10} context through EGL ({text}); "
            "install Mesa's EGL and GL drivers: apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri"
        ) from None


def is_software(ctx: moderngl.Context) -> bool:
    """llvmpipe and friends rasterise on CPU threads: GPU timer queries mean nothing there."""
    renderer = ctx.info.get("GL_RENDERER", "").lower()
    return any(name in renderer for name in ("llvmpipe", "softpipe", "swiftshader", "software"))
