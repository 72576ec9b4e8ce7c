"""What the lighting passes bind, in one place.

Every pass that shades (the screen pass, light volumes, tiled shading, forward, transparent) takes
its lighting inputs from here, not from each other: ambient and directional light and the HDR
clamp (uniforms of common/lights.glsl), the AO that lighting uses (the name "ao" on the frame's
blackboard, white where nothing made it), and the frame's point and spot light records, one
storage buffer uploaded once per frame whichever passes read it; the environment (its
irradiance and prefiltered maps and the BRDF table) and the shadow map of the key light.
"""

from __future__ import annotations

from time import perf_counter

import moderngl
import numpy as np

from viewer.render import gbuffer
from viewer.render.gpu.bindings import Sampled, SamplerBinder, linear
from viewer.render.gpu.gpu_scene import set_uniforms
from viewer.render.lighting.ibl import SPECULAR_SIZE, dfg_table, prefilter_levels
from viewer.scene import transforms
from viewer.scene.environment import rotation_y

RECORDS_BINDING = 0  # the storage-buffer binding of `PunctualLight lights[]` in every shader


def grow_buffer(ctx: moderngl.Context, buffer: moderngl.Buffer | None, size: int, minimum: int = 64) -> moderngl.Buffer:
    """`buffer` if it holds `size` bytes, else a new one (the old one released): grown, never shrunk."""
    if buffer is None or buffer.size < size:
        if buffer is not None:
            buffer.release()
        buffer = ctx.buffer(reserve=max(size, minimum))
    return buffer


def lit_directional(frame) -> list:
    """The directional lights the shaders get (at most 8 with intensity > 0), in order."""
    return [l for l in frame.directional if l.intensity > 0][:8]


def environment_sampled(frame) -> bool:
    """Whether this frame samples the environment's specular lobe (a still frame being refined,
    after its first, with lighting.environment_samples > 0 and a map to sample) instead of the
    split sum (shaders/common/environment_sampled.glsl)."""
    return bool(frame.refining and frame.refine_index > 0 and frame.settings.lighting.environment_samples > 0
                and environment_map(frame) and frame.pool.has("env_source"))


def shadowed_light(frame) -> int:
    """Index (in lit_directional) of the light with the shadow map: the brightest."""
    dirs = lit_directional(frame)
    return int(np.argmax([max(l.color) * l.intensity for l in dirs])) if dirs else 0


def light_uniforms(frame) -> dict:
    """Ambient, directional lights and the HDR clamp, for common/lights.glsl (the environment's
    uniforms are `LightingInputs.environment_uniforms`)."""
    s = frame.settings.lighting
    dirs = lit_directional(frame)
    scale = s.intensity_scale
    direction = [tuple(np.asarray(l.direction, float) / max(np.linalg.norm(l.direction), 1e-30)) for l in dirs]
    radiance = [tuple(np.asarray(l.color, float) * l.intensity * scale) for l in dirs]
    pad = 8 - len(dirs)
    return {
        "u_dir_count": len(dirs),
        "u_dir_direction": direction + [(0.0, -1.0, 0.0)] * pad,
        "u_dir_radiance": radiance + [(0.0, 0.0, 0.0)] * pad,
        "u_ambient": tuple(_uniform_radiance(frame) * scale),
        "u_hdr_clamp": float(s.hdr_clamp),
        "u_use_ambient": bool(s.ambient),
        "u_use_directional": bool(s.directional),
        "u_shadow_light": shadowed_light(frame),
    }


def _uniform_radiance(frame) -> np.ndarray:
    """A uniform environment's radiance times its intensity (zero for a map: the map lights)."""
    env = frame.environment
    if env is None:  # a frame made without one: the scene's ambient colour
        return np.asarray(frame.scene.ambient_color, float) * frame.scene.ambient_intensity
    if not env.uniform:
        return np.zeros(3)
    return env.pixels[0, 0].astype(np.float64) * frame.settings.lighting.environment_intensity


def environment_map(frame) -> bool:
    """Whether this frame shades with the prefiltered map: the environment is not uniform and
    its pass is in the plan. (A plan that forces every pass prefilters a uniform one too; its
    colour still shades, so that forcing changes no pixel.)"""
    env = frame.environment
    return (env is not None and not env.uniform and frame.plan is not None
            and frame.plan.produced("environment") is not None and frame.pool.has("env_specular"))


class LightingInputs:
    """Per renderer: the light-record buffer, filled at most once per frame."""

    def __init__(self, ctx: moderngl.Context):
        self.ctx = ctx
        self.records: moderngl.Buffer | None = None
        self._filled_for = None  # the FrameContext whose records the buffer holds
        self._dfg: moderngl.Texture | None = None
        self._sheen: moderngl.Texture | None = None
        self._nearest_mip: moderngl.Sampler | None = None

    @staticmethod
    def defines(frame) -> dict:
        """Shader defines of the lighting inputs: AO_DIRECT where AO scales direct light too,
        ENV_MAP where the environment is a prefiltered map (not a uniform colour)."""
        out = {"AO_DIRECT": 1} if frame.settings.ssao.direct else {}
        if environment_map(frame):
            out["ENV_MAP"] = 1
            if frame.settings.lighting.environment_rotation % 360.0 != 0.0:
                out["ENV_ROTATED"] = 1
            if environment_sampled(frame):
                out["ENV_SAMPLED"] = 1
        shadow = frame.resources.get("shadow")
        if shadow is not None:
            out["SHADOWS"] = 1
            out["SHADOW_TAPS"] = shadow.taps
        if frame.plan is not None and frame.plan.traits is not None:  # the scene's material features
            out.update(gbuffer.feature_defines(frame.plan.traits.material_features))
        return out

    def environment_uniforms(self, frame) -> dict:
        """The environment's scale, rotation and the prefiltered map's levels."""
        s = frame.settings.lighting
        out = {"u_env_rotation": transforms.gl_bytes(rotation_y(s.environment_rotation))}
        if environment_map(frame):
            scale = float(s.environment_intensity) * float(s.intensity_scale)
            out["u_env_scale"] = scale
            out["u_env_max_lod"] = float(prefilter_levels(*SPECULAR_SIZE) - 1)
        return out

    def dfg(self) -> moderngl.Texture:
        """The split-sum BRDF table, made once per renderer (bilinear, clamped)."""
        if self._dfg is None:
            table = dfg_table()
            self._dfg = self.ctx.texture((table.shape[1], table.shape[0]), 2, np.ascontiguousarray(table).tobytes(), dtype="f4")
            self._dfg.filter = (moderngl.LINEAR, moderngl.LINEAR)
            self._dfg.repeat_x = self._dfg.repeat_y = False
        return self._dfg

    def nearest_mip(self) -> moderngl.Sampler:
        """Bilinear within the nearest mip level: half a trilinear fetch, for the clearcoat's
        reflection (shaders/common/environment.glsl: coat_env_radiance). It wraps in x and clamps
        in y as the map's own filtering does (viewer/render/passes/environment.py)."""
        if self._nearest_mip is None:
            self._nearest_mip = self.ctx.sampler(filter=(moderngl.LINEAR_MIPMAP_NEAREST, moderngl.LINEAR), repeat_x=True, repeat_y=False)
        return self._nearest_mip

    def sheen_albedo(self) -> moderngl.Texture:
        """The sheen table by (cos theta, roughness): E, the Lambertian base's term and the
        visibility's q (viewer/render/lighting/sheen_table.py, float64 quadrature once per
        process), uploaded once per renderer; bilinear, clamped."""
        if self._sheen is None:
            from viewer.render.lighting.sheen_table import sheen_albedo_table

            table = np.ascontiguousarray(sheen_albedo_table(), dtype=np.float32)
            self._sheen = self.ctx.texture((table.shape[1], table.shape[0]), table.shape[2], table.tobytes(), dtype="f4")
            self._sheen.filter = (moderngl.LINEAR, moderngl.LINEAR)
            self._sheen.repeat_x = self._sheen.repeat_y = False
        return self._sheen

    def bind(self, frame, binder: SamplerBinder, ao: bool = True) -> None:
        """Light uniforms, and the AO lighting uses on `u_ao` (white unless `ao` and AO ran)."""
        program = binder.program
        name = frame.alias("ao") if ao else None
        binder.bind("u_ao", linear(name, "white"))  # bilinear: a half-resolution AO reads smoothly
        binder.bind("u_dfg", self.dfg())
        if frame.plan is not None and frame.plan.traits is not None and "sheen" in frame.plan.traits.material_features:
            binder.bind("u_sheen_albedo", self.sheen_albedo())
        if environment_map(frame):
            if environment_sampled(frame):
                source = frame.pool.texture("env_source")
                binder.bind("u_env_source", source)  # trilinear, set by its pass
                set_uniforms(program, {"u_env_source_texels": float(source.size[0] * source.size[1]),
                                       "u_sample_index": int(frame.refine_index), "u_sample_count": int(frame.refine_frames),
                                       "u_env_samples": int(frame.settings.lighting.environment_samples)})
            binder.bind("u_env_specular", frame.pool.texture("env_specular"))  # trilinear, set by its pass
            binder.bind("u_env_specular_coat", Sampled(frame.pool.texture("env_specular"), sampler=self.nearest_mip()))
            binder.bind("u_env_irradiance", frame.pool.texture("env_irradiance"))
        set_uniforms(program, light_uniforms(frame))
        set_uniforms(program, self.environment_uniforms(frame))
        shadow = frame.resources.get("shadow")
        if shadow is not None:
            binder.bind("u_shadow_map", shadow.texture)
            set_uniforms(program, shadow.uniforms)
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
        for name in ("_dfg", "_sheen", "_nearest_mip", "records"):
            obj = getattr(self, name)
            if obj is not None:
                obj.release()
                setattr(self, name, None)
        self._filled_for = None
