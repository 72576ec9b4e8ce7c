"""The headless core: `Renderer(ctx, size).render(scene, camera, settings, time) -> Frame`.

The CLI, the window and the tests all call this. It uploads a scene once, plans the frame
(re-planning only when the scene, the settings or the size change), allocates the targets
the plan needs, runs the passes in order with per-pass timing, and returns a Frame whose
targets read back as numpy arrays (row 0 = top of the image).
"""

from __future__ import annotations

import json
from time import perf_counter

import moderngl
import numpy as np

from viewer.errors import ViewerError
from viewer.render import gbuffer, pipeline
from viewer.render.camera import FrameCamera
from viewer.render.framegraph import Plan, SceneTraits, plan_frame
from viewer.render.gl_raw import clip_control, has_clip_control
from viewer.render.gpu_scene import GpuScene
from viewer.render.lights import LightPacker, visible
from viewer.render.passes.base import FrameContext, MotionState, PassHelpers
from viewer.render.settings import Settings
from viewer.render.shaders import ShaderLibrary
from viewer.render.targets import TargetPool
from viewer.render.timing import PassTimer
from viewer.scene import transforms
from viewer.scene.model import Camera, Scene

MAX_SIZE = 16384


def check_size(size) -> tuple[int, int]:
    w, h = (int(v) for v in size)
    if not (1 <= w <= MAX_SIZE and 1 <= h <= MAX_SIZE):
        raise ViewerError(f"bad size {w}x{h}: each side must be in 1..{MAX_SIZE}")
    return w, h


class Renderer:
    def __init__(self, ctx: moderngl.Context, size: tuple[int, int] = (1280, 720), timing: str = "auto"):
        self.ctx = ctx
        self.size = check_size(size)
        self.shaders = ShaderLibrary(ctx)
        self.shaders.register("gbuffer_samplers", gbuffer.glsl_samplers())
        self.pool = TargetPool(ctx)
        self.pool.resize(self.size)
        self.passes = pipeline.standard_passes()
        self.helpers = PassHelpers(ctx)
        self.timer = PassTimer(ctx, timing)
        self.packer = LightPacker()
        self.reversed_z_ok = has_clip_control(ctx)  # else gbuffer.depth = reversed falls back to standard
        self._gpu: GpuScene | None = None
        self._plan_key = None
        self._plan: Plan | None = None
        self.plans_made = 0  # how often the frame was re-planned (tests check it stays put)
        self._previous = None  # (scene id, size, FrameCamera, instance matrices) of the last frame
        self.frame_index = 0

    # ---- planning ---------------------------------------------------------------------
    def plan(self, scene: Scene, settings: Settings, inputs=(), camera_moving: bool = False) -> Plan:
        """Re-planned only when what the scene calls for, the settings or the size change."""
        traits = SceneTraits.of(scene, inputs, camera_moving)
        key = (traits, json.dumps(settings.to_dict(), sort_keys=True), self.size)
        if key != self._plan_key:
            self._plan = plan_frame(self.passes, traits, settings, pipeline.view_output(settings.render.view, settings), self.size,
                                    pipeline.descriptors(settings))
            self._plan_key = key
            self.plans_made += 1
            for p, step in zip(self.passes, self._plan.steps):
                if not step.runs:
                    p.release()  # buffers and meshes of passes the plan dropped; re-made on demand
        return self._plan

    def resize(self, size: tuple[int, int]) -> None:
        size = check_size(size)
        if size != self.size:
            self.size = size
            self.pool.resize(size)
            self._plan_key = None

    # ---- rendering --------------------------------------------------------------------
    def render(self, scene: Scene, camera: Camera | None = None, settings: Settings | None = None, time: float = 0.0,
               inputs: dict | None = None, shutter: float | None = None, previous_camera: Camera | None = None,
               aspect: float | None = None) -> "Frame":
        """`inputs` hands arrays the renderer cannot make itself, e.g. {"ao_reference": (H, W)}.

        Motion (the velocity target, motion blur) is measured against the previous frame this
        renderer drew of the same scene, or, with `shutter` S, against the scene at time - S
        seen by `previous_camera` (default: the same camera): the frame at T with motion since
        T - S. `aspect` overrides the projection's width / height (non-square pixels)."""
        settings = settings or Settings()
        inputs = inputs or {}
        w, h = self.size
        camera = camera or scene.default_camera(w / h)
        gpu = self._upload(scene)
        reversed_z = settings.gbuffer.depth == "reversed" and self.reversed_z_ok
        fcam = FrameCamera.build(camera, self.size, aspect, reversed_z)
        matrices = scene.instance_matrices(time)
        motion = self._motion(scene, fcam, matrices, time, shutter, previous_camera, aspect)
        plan = self.plan(scene, settings, tuple(inputs), motion.camera_moved)
        self.pool.realize(plan.targets)
        t0 = perf_counter()
        # The light path, all vectorised: animate, pack, frustum-cull. Its Python cost is reported.
        all_records = self.packer.records(scene.punctual_parts(time), fcam.position, settings.lighting.intensity_scale)
        records = all_records[visible(all_records, fcam.view_proj_rel)]
        light_ms = (perf_counter() - t0) * 1e3
        frame = FrameContext(self.ctx, self.shaders, self.pool, gpu, fcam, settings, records, matrices, float(time),
                             self.size, self.helpers, inputs, directional=scene.directional_at(time), motion=motion,
                             live=plan.live, plan=plan)
        frame.stats["light_cpu_ms"] = light_ms
        self.timer.begin_frame()
        self.ctx.viewport = (0, 0, w, h)
        if reversed_z:
            clip_control(True)
        try:
            for step in plan.running:
                p = next(p for p in self.passes if p.name == step.name)
                with self.timer.measure(step.name):
                    p.execute(frame)
        finally:
            if reversed_z:
                clip_control(False)  # the window's UI and anyone else sharing the context expect GL's default
        self.frame_index += 1
        self._previous = (id(scene), self.size, fcam, matrices)
        frame.stats["lights_visible"] = len(records)
        frame.stats["lights_total"] = len(all_records)
        frame.stats["light_cpu_ms"] += frame.stats.pop("light_upload_ms", 0.0)
        return Frame(self, plan, fcam, settings, dict(self.timer.ms), frame.stats, self.frame_index)

    def _motion(self, scene, fcam: FrameCamera, matrices, time, shutter, previous_camera, aspect) -> MotionState:
        if shutter is not None:
            prev_cam = FrameCamera.build(previous_camera or fcam.camera, self.size, aspect)
            prev_matrices = scene.instance_matrices(time - shutter)
        elif self._previous is not None and self._previous[:2] == (id(scene), self.size):
            prev_cam, prev_matrices = self._previous[2], self._previous[3]
        else:
            prev_cam, prev_matrices = fcam, matrices
        prev_vp = prev_cam.projection @ prev_cam.view @ transforms.translation(fcam.position)
        # Compared as matrices, not through prev_vp: view @ translation(position) is only equal
        # to the rotation up to rounding.
        moved = not (np.array_equal(prev_cam.view, fcam.view) and np.array_equal(prev_cam.projection, fcam.projection))
        return MotionState(prev_vp, prev_matrices, moved)

    def _upload(self, scene: Scene) -> GpuScene:
        if self._gpu is None or self._gpu.scene is not scene:
            if self._gpu is not None:
                self._gpu.release()
            self._gpu = GpuScene(self.ctx, scene)
            self._plan_key = None
        return self._gpu

    def gbuffer_bytes(self, settings: Settings, live=frozenset()) -> int:
        return sum(r["bytes"] for r in gbuffer.layout_table(settings, self.size, live))

    def release(self) -> None:
        for p in self.passes:
            p.release()
        if self._gpu is not None:
            self._gpu.release()
            self._gpu = None
        self.pool.release_all()
        self.helpers.release()
        self.timer.release()
        self.shaders.release()


class Frame:
    """One rendered frame. Its targets can be read until the renderer draws the next frame."""

    def __init__(self, renderer: Renderer, plan: Plan, camera: FrameCamera, settings: Settings,
                 timings: dict, stats: dict, index: int):
        self._renderer = renderer
        self.plan = plan
        self.camera = camera
        self.settings = settings
        self.timings = timings
        self.stats = stats
        self.index = index

    @property
    def size(self) -> tuple[int, int]:
        return self.camera.size

    @property
    def total_ms(self) -> float:
        return float(sum(self.timings.values()))

    def _texture(self, name: str) -> moderngl.Texture:
        if self._renderer.frame_index != self.index:
            raise RuntimeError("this frame's targets were overwritten by a later render")
        if not self._renderer.pool.has(name):
            raise KeyError(f"target '{name}' was not produced by this frame's plan")
        return self._renderer.pool.texture(name)

    def target(self, name: str) -> np.ndarray:
        """A target as stored: (H, W, C) (or (H, W) for one channel), row 0 = top."""
        tex = self._texture(name)
        desc = pipeline.descriptors(self.settings)[name]
        if desc.depth:
            data = np.frombuffer(tex.read(alignment=1), dtype=np.float32)
            comps, dtype = 1, np.float32
        else:
            dtype = {"f1": np.uint8, "nu2": np.uint16, "f2": np.float16, "f4": np.float32}[desc.dtype]
            data = np.frombuffer(tex.read(alignment=1), dtype=dtype)
            comps = desc.components
        w, h = tex.size
        arr = data.reshape(h, w, comps)[::-1]
        return np.ascontiguousarray(arr[..., 0] if comps == 1 else arr)

    def image(self) -> np.ndarray:
        """The view's picture, (H, W, 3) uint8 sRGB."""
        return self.target(self.plan.output)[..., :3]

    def save_png(self, path) -> None:
        from PIL import Image

        Image.fromarray(self.image()).save(path)
