"""What the lighting passes bind, in one place.

Every pass that shades (the screen pass, light volumes, tiled shading, forward, transparent) takes
its lighting inputs from here, not from each other: ambient and directional light and the HDR
clamp (uniforms of common/lights.glsl), the AO that lighting uses (the name "ao" on the frame's
blackboard, white where nothing made it), and the frame's point and spot light records, one
storage buffer uploaded once per frame whichever passes read it. Shadows and the environment
will join here.
"""

from __future__ import annotations

from time import perf_counter

import moderngl
import numpy as np

from viewer.render.bindings import SamplerBinder, linear
from viewer.render.gpu_scene import set_uniforms

RECORDS_BINDING = 0  # the storage-buffer binding of `PunctualLight lights[]` in every shader


def grow_buffer(ctx: moderngl.Context, buffer: moderngl.Buffer | None, size: int, minimum: int = 64) -> moderngl.Buffer:
    """`buffer` if it holds `size` bytes, else a new one (the old one released): grown, never shrunk."""
    if buffer is None or buffer.size < size:
        if buffer is not None:
            buffer.release()
        buffer = ctx.buffer(reserve=max(size, minimum))
    return buffer


def light_uniforms(frame) -> dict:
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


class LightingInputs:
    """Per renderer: the light-record buffer, filled at most once per frame."""

    def __init__(self, ctx: moderngl.Context):
        self.ctx = ctx
        self.records: moderngl.Buffer | None = None
        self._filled_for = None  # the FrameContext whose records the buffer holds

    @staticmethod
    def defines(frame) -> dict:
        """Shader defines of the lighting inputs: AO_DIRECT where AO scales direct light too."""
        return {"AO_DIRECT": 1} if frame.settings.ssao.direct else {}

    def bind(self, frame, binder: SamplerBinder, ao: bool = True) -> None:
        """Light uniforms, and the AO lighting uses on `u_ao` (white unless `ao` and AO ran)."""
        program = binder.program
        name = frame.alias("ao") if ao else None
        binder.bind("u_ao", linear(name, "white"))  # bilinear: a half-resolution AO reads smoothly
        set_uniforms(program, light_uniforms(frame))
        set_uniforms(program, {"u_ao_strength": float(frame.settings.ssao.intensity)})

    def bind_records(self, frame, count: int | None = None) -> int:
        """The frame's light records on RECORDS_BINDING; returns how many a shader may read."""
        if self._filled_for is not frame:
            t0 = perf_counter()
            records = frame.light_records
            data = np.ascontiguousarray(records if len(records) else np.zeros((1, 16), np.float32)).tobytes()
            self.records = grow_buffer(self.ctx, self.records, len(data), 4096)
            self.records.write(data)
            self._filled_for = frame
            frame.stats["light_upload_ms"] = frame.stats.get("light_upload_ms", 0.0) + (perf_counter() - t0) * 1e3
        self.records.bind_to_storage_buffer(RECORDS_BINDING)
        n = len(frame.light_records)
        return n if count is None else min(n, count)

    def release(self) -> None:
        if self.records is not None:
            self.records.release()
            self.records = None
        self._filled_for = None
