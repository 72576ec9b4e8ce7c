"""The lighting passes' two draws where the feature mask splits the frame (gbuffer.py's docstring
says why): the core program on the pixels whose stencil is 0, the material extensions' program on
those whose stencil is 1. Where the frame does not split, one draw of the full program."""

from __future__ import annotations

from contextlib import contextmanager

from viewer.render import gbuffer
from viewer.render.gpu import gl_raw

CORE_PIXELS, FEATURE_PIXELS = 0, 1  # the stencil values the G-buffer pass writes
MATERIAL_DEFINES = frozenset(gbuffer.FEATURE_DEFINES.values())


def splits(frame) -> bool:
    return frame.plan is not None and gbuffer.splits_by_feature(frame.settings, frame.plan.traits)


def lighting_draws(frame, defines: dict) -> list[tuple[dict, int | None]]:
    """(defines, stencil value or None for no test) of each draw of a lighting pass."""
    if not splits(frame):
        return [(defines, None)]
    core = {k: v for k, v in defines.items() if k not in MATERIAL_DEFINES}
    return [(core, CORE_PIXELS), (defines, FEATURE_PIXELS)]


def stencil_ref(material) -> int:
    """What the G-buffer pass writes for a material's pixels."""
    return FEATURE_PIXELS if gbuffer.lighting_features(material.features()) else CORE_PIXELS


@contextmanager
def stencil_equal(ref: int | None):
    """Draws inside touch only the pixels whose stencil is `ref` (None: every pixel). The
    framebuffer drawn to must attach the stencil-carrying depth target: without a stencil buffer
    GL passes every pixel."""
    if ref is None:
        yield
        return
    gl_raw.stencil_equal(ref)
    try:
        yield
    finally:
        gl_raw.stencil_off()


@contextmanager
def stencil_written(frame, fbo):
    """The G-buffer pass's draws inside write each material's stencil_ref where they pass the
    depth test (the caller sets it per material with gl_raw.stencil_write); a no-op where the
    frame does not split."""
    if not splits(frame):
        yield False
        return
    gl_raw.clear_stencil(fbo, CORE_PIXELS)
    try:
        yield True
    finally:
        gl_raw.stencil_off()
