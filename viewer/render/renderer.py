"""The headless core: `Renderer(ctx, size).render(scene, camera, settings, time) -> Frame`.

The CLI, the window and the tests all call this. It uploads a scene once, plans the frame
(re-planning only when what the frame calls for, the settings or the sizes change), allocates
the targets the plan needs, runs the passes in order with per-pass timing when profiling, and
returns a Frame whose targets read back as numpy arrays (row 0 = top of the image).

Two sizes: the output size (what the caller asked for: the window, the PNG) and the render size
(what the scene is rendered at; the output size unless `render_size` says otherwise). The present
pass resamples from one to the other.
"""

from __future__ import annotations

import json
from time import perf_counter

import moderngl
import numpy as np

from viewer.errors import ViewerError
from viewer.render import gbuffer
from viewer.render.graph import pipeline
from viewer.render.camera import FrameCamera
from viewer.render.gpu.context import is_software
from viewer.render.graph.frame_context import FrameContext, MotionState
from viewer.render.graph.framegraph import Plan, plan_frame
from viewer.render.graph.fullscreen import ScreenResources
from viewer.render.gpu.gl_raw import clip_control, has_clip_control
from viewer.render.gpu.gpu_scene import GpuScene
from viewer.render.lighting.lighting_inputs import LightingInputs
from viewer.render.lighting.lights import LightPacker, visible
from viewer.render.graph.scene_traits import SceneTraits, scale_between
from viewer.render.settings import Settings
from viewer.render.gpu.shaders import ShaderLibrary
from viewer.render.graph.jitter import halton_jitter
from viewer.render.graph.targets import TargetPool, read_target
from viewer.render.graph.timing import PassTimer
from viewer.render.graph.views import find_view
from viewer.scene import transforms
from viewer.scene.environment import frame_environment
from viewer.scene.model import Camera, Scene

MAX_SIZE = 16384
# Settings groups that change no pass, target or shader: changing them does not re-plan.
PLAN_NEUTRAL_GROUPS = ("profile",)


def refine_jitter(index: int) -> tuple[float, float]:
    """The sub-pixel offset (pixels) of refinement frame `index`: none for the first (the still
    image starts from the frame as it is), then the Halton (2, 3) sequence."""
    return (0.0, 0.0) if index == 0 else halton_jitter(index - 1)


def refine_limit(settings) -> int:
    """How many jittered frames a still image takes: render.refine_frames."""
    return max(0, int(settings.render.refine_frames))


# Temporal AA cycles through this many offsets of the sequence: enough to cover the pixel evenly
# within the history's memory (1 / aa.taa_alpha frames), short enough to repeat before a slow
# pan's drift shows.
TAA_PERIOD = 16


def check_size(size) -> tuple[int, int]:
    w, h = (int(v) for v in size)
    if not (1 <= w <= MAX_SIZE and 1 <= h <= MAX_SIZE):
        raise ViewerError(f"bad size {w}x{h}: each side must be in 1..{MAX_SIZE}")
    return w, h


class Renderer:
    def __init__(self, ctx: moderngl.Context, size: tuple[int, int] = (1280, 720), timing: str = "auto",
                 render_size: tuple[int, int] | None = None):
        self.ctx = ctx
        self.size = check_size(size)  # the output size
        self.render_size = check_size(render_size or size)
        self.shaders = ShaderLibrary(ctx)
        self.shaders.register("gbuffer_samplers", gbuffer.glsl_samplers())
        self.pool = TargetPool(ctx)
        self.pool.resize(self.render_size, self.size)
        self.passes = pipeline.standard_passes()
        self.screen = ScreenResources(ctx)
        self.lighting = LightingInputs(ctx)
        self.timer = PassTimer(ctx, timing)
        self.packer = LightPacker()
        self.reversed_z_ok = has_clip_control(ctx)  # else gbuffer.depth = reversed falls back to standard
        self.software = is_software(ctx)
        self._gpu: GpuScene | None = None
        self._plan_key = None
        self._plan: Plan | None = None
        self.plans_made = 0  # how often the frame was re-planned (tests check it stays put)
        self._previous = None  # (scene id, render size, FrameCamera, Pose) of the last frame
        self.frame_index = 0
        self._refine_key = None  # what the accumulated image was made of
        self.refine_index = 0  # jittered frames in the accumulated image, minus one
        self.refine_complete = False  # the still image has all its frames: later ones add nothing
        self.taa_index = 0  # temporal AA's frames so far: the index into the jitter sequence

    # ---- planning ---------------------------------------------------------------------
    def plan(self, scene: Scene, settings: Settings, inputs=(), camera_moving: bool = False, refining: bool = False,
             animated: bool | None = None, environment=None, camera=None) -> Plan:
        """Re-planned only when what the frame calls for, the settings or the sizes change.
        `animated`: whether meshes move this frame (default: whether the scene animates any);
        `environment`: the frame's, if the caller has resolved it already; `camera`: the frame's
        FrameCamera (default: the scene's default view at the render size)."""
        if camera is None:
            camera = pipeline.default_frame_camera(scene, self.size, self.render_size)
        environment = environment or frame_environment(scene, settings)
        traits = SceneTraits.of(scene, inputs, camera_moving, upscaled=self.render_size != self.size,
                                render_scale=scale_between(self.render_size, self.size), software=self.software,
                                refining=refining, animated=animated, environment=environment,
                                environment_intensity=settings.lighting.environment_intensity, camera=camera)
        planned = {k: v for k, v in settings.to_dict().items() if k not in PLAN_NEUTRAL_GROUPS}
        key = (traits, json.dumps(planned, sort_keys=True), self.size, self.render_size)
        if key != self._plan_key:
            self._plan = plan_frame(self.passes, traits, settings, find_view(settings.render.view), self.size,
                                    self.render_size)
            self._plan_key = key
            self.plans_made += 1
            for p, step in zip(self.passes, self._plan.steps):
                if not step.runs:
                    p.release()  # buffers and meshes of passes the plan dropped; re-made on demand
        return self._plan

    def resize(self, size: tuple[int, int], render_size: tuple[int, int] | None = None) -> None:
        """A new output size, and render size (default: the output size)."""
        size = check_size(size)
        render_size = check_size(render_size or size)
        if (size, render_size) != (self.size, self.render_size):
            self.size, self.render_size = size, render_size
            self.pool.resize(render_size, size)
            self._plan_key = None

    # ---- rendering --------------------------------------------------------------------
    def render(self, scene: Scene, camera: Camera | None = None, settings: Settings | None = None, time: float = 0.0,
               inputs: dict | None = None, shutter: float | None = None, previous_camera: Camera | None = None,
               aspect: float | None = None, refine: bool = False,
               present_into: moderngl.Framebuffer | None = None) -> "Frame":
        """`inputs` hands arrays the renderer cannot make itself, e.g. {"ao_reference": (H, W)}.

        `refine`: still-frame refinement. While a frame is made of exactly what the previous one
        was (scene, time, camera, settings, sizes), each new frame is drawn with the next sub-pixel
        jitter (the Halton (2, 3) sequence) and averaged in linear light with those before it, up to
        refine_limit(settings) (render.refine_frames); frames after that show the same image. Any
        change starts a new image. `Frame.refined` says how many are in.

        `present_into`: a framebuffer of the output size (a window's) that the present pass draws
        into directly, where it runs, instead of its own target: one full-size copy less.
        `Frame.presented` says whether it did; if not, the picture is in `plan.output`.

        Motion (the velocity target, motion blur) is measured against the previous frame this
        renderer drew of the same scene, or, with `shutter` S, against the scene at time - S
        seen by `previous_camera` (default: the same camera): the frame at T with motion since
        T - S. `aspect` overrides the projection's width / height (non-square pixels); by default
        it is the output's, whatever the render size."""
        settings = settings or Settings()
        inputs = inputs or {}
        w, h = self.size
        camera = camera or scene.default_camera(w / h)
        gpu = self._upload(scene)
        reversed_z = settings.gbuffer.depth == "reversed" and self.reversed_z_ok
        refining = self._refinement(refine, scene, camera, settings, time, inputs, shutter, aspect)
        jitter = refine_jitter(self.refine_index) if refining and settings.render.refine_subpixel else (0.0, 0.0)
        fcam = FrameCamera.build(camera, self.render_size, aspect or w / h, reversed_z, jitter)
        pose = scene.pose(time)
        motion = self._motion(scene, fcam, pose, time, shutter, previous_camera, aspect or w / h)
        # Meshes move on screen only where this pose differs from the one motion is measured
        # against: a paused animation needs no velocity target.
        pose_moved = scene.geometry_animated and not pose.same_as(motion.previous_pose)
        environment = frame_environment(scene, settings)  # resolved once: the plan and the passes share it
        plan = self.plan(scene, settings, tuple(inputs), motion.camera_moved, refining, animated=pose_moved,
                         environment=environment, camera=fcam)
        taa = plan.step("taa").runs
        if taa:  # temporal AA: a new sub-pixel offset every frame (motion is judged unjittered)
            self.taa_index += 1
            fcam = FrameCamera.build(camera, self.render_size, aspect or w / h, reversed_z,
                                     halton_jitter(self.taa_index % TAA_PERIOD))
        self.pool.realize(plan.targets)
        t0 = perf_counter()
        # The light path, all vectorised: animate, pack, frustum-cull. Its Python cost is reported.
        all_records = self.packer.records(scene.punctual_parts(time), fcam.position, settings.lighting.intensity_scale)
        records = all_records[visible(all_records, fcam.view_proj_rel)]
        light_ms = (perf_counter() - t0) * 1e3
        frame = FrameContext(self.ctx, self.shaders, self.pool, gpu, fcam, settings, records, pose, float(time),
                             self.render_size, self.screen, self.lighting, inputs, directional=scene.directional_at(time),
                             motion=motion, live=plan.live, plan=plan, output_size=self.size,
                             refine_index=self.refine_index, refine_complete=self.refine_complete,
                             refining=refining, refine_frames=refine_limit(settings),
                             sample_index=self.refine_index if refining else self.taa_index % TAA_PERIOD if taa else 0,
                             present_into=present_into,
                             environment=environment, frame_number=self.frame_index)
        frame.stats["light_cpu_ms"] = light_ms
        self.timer.begin_frame(settings.profile.fence)
        if reversed_z:
            clip_control(True)
        try:
            for step in plan.running:
                p = next(p for p in self.passes if p.name == step.name)
                frame.current_step = step
                key = p.content_key(frame)
                if key is not None and all(self.pool.is_current(t, key) for t in step.writes):
                    frame.stats.setdefault("kept", []).append(step.name)  # persistent contents still hold
                    continue
                self._default_state(fcam)
                with self.timer.measure(step.name):
                    p.execute(frame)
                if key is not None:
                    for t in step.writes:
                        self.pool.mark_current(t, key)
            self._default_state(fcam)
        finally:
            if reversed_z:
                clip_control(False)  # the window's UI and anyone else sharing the context expect GL's default
        self.timer.end_frame()
        self.frame_index += 1
        self._previous = (id(scene), self.render_size, fcam, pose)
        frame.stats["lights_visible"] = len(records)
        frame.stats["lights_total"] = len(all_records)
        frame.stats["light_cpu_ms"] += frame.stats.pop("light_upload_ms", 0.0)
        out = Frame(self, plan, fcam, settings, dict(self.timer.ms), frame.stats, self.frame_index)
        out.refined = self.refine_index + 1 if refining else 0
        out.presented = present_into is not None and plan.step("present").runs
        return out

    def reset_history(self) -> None:
        """Forget temporal AA's history (a camera cut the renderer cannot see from the motion); the
        jitter sequence starts over too, so that the frames after a reset are the same every time."""
        next(p for p in self.passes if p.name == "taa").reset_requested = True
        self.taa_index = 0

    def _refinement(self, refine, scene, camera, settings, time, inputs, shutter, aspect) -> bool:
        """Whether this frame refines, and which jittered frame it is (self.refine_index)."""
        limit = refine_limit(settings)
        if not (refine and limit > 0 and shutter is None):
            self._refine_key, self.refine_index, self.refine_complete = None, 0, False
            return False
        key = (id(scene), time, repr(camera), json.dumps(settings.to_dict(), sort_keys=True), self.size, self.render_size,
               tuple(sorted((k, id(v)) for k, v in inputs.items())), aspect)
        if key == self._refine_key:
            # Once every frame is in, a further one must not be added to the sum again.
            self.refine_complete = self.refine_index + 1 >= limit
            self.refine_index = min(self.refine_index + 1, limit - 1)
        else:
            self._refine_key, self.refine_index, self.refine_complete = key, 0, False
        return True

    def _default_state(self, camera: FrameCamera) -> None:
        """The GL state every pass starts from (and the frame ends with): no depth test, blending
        or culling, counter-clockwise fronts, the camera's nearer-wins depth function."""
        ctx = self.ctx
        ctx.disable(moderngl.DEPTH_TEST | moderngl.BLEND | moderngl.CULL_FACE)
        ctx.depth_func = camera.depth_nearer
        ctx.cull_face = "back"
        ctx.front_face = "ccw"
        ctx.blend_func = moderngl.ONE, moderngl.ONE
        ctx.blend_equation = moderngl.FUNC_ADD

    def _motion(self, scene, fcam: FrameCamera, pose, time, shutter, previous_camera, aspect) -> MotionState:
        if shutter is not None:
            prev_cam = FrameCamera.build(previous_camera or fcam.camera, self.render_size, aspect)
            prev_pose = scene.pose(time - shutter)
        elif self._previous is not None and self._previous[:2] == (id(scene), self.render_size):
            prev_cam, prev_pose = self._previous[2], self._previous[3]
        else:
            prev_cam, prev_pose = fcam, pose
        prev_vp = prev_cam.unjittered @ prev_cam.view @ transforms.translation(fcam.position)
        # Compared as matrices, not through prev_vp: view @ translation(position) is only equal
        # to the rotation up to rounding. A refinement's sub-pixel jitter is no motion.
        moved = not (np.array_equal(prev_cam.view, fcam.view) and np.array_equal(prev_cam.unjittered, fcam.unjittered))
        return MotionState(prev_vp, prev_pose, moved, prev_cam)

    def _upload(self, scene: Scene) -> GpuScene:
        if self._gpu is None or self._gpu.scene is not scene:
            if self._gpu is not None:
                self._gpu.release()
            self._gpu = GpuScene(self.ctx, scene, self.shaders)
            self._plan_key = None
        return self._gpu

    def gbuffer_bytes(self, settings: Settings, live=frozenset(), traits=None) -> int:
        return sum(r["bytes"] for r in gbuffer.layout_table(settings, self.render_size, live, traits))

    def release(self) -> None:
        for p in self.passes:
            p.release()
        if self._gpu is not None:
            self._gpu.release()
            self._gpu = None
        self.pool.release_all()
        self.screen.release()
        self.lighting.release()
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
        self.refined = 0  # still-frame refinement: jittered frames averaged in this picture
        self.presented = False  # the present pass drew into the caller's framebuffer (present_into)

    @property
    def size(self) -> tuple[int, int]:
        """The render size (the G-buffer's and every effect's)."""
        return self.camera.size

    @property
    def output_size(self) -> tuple[int, int]:
        return self.plan.size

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
        return read_target(tex, self.plan.targets[name])

    def image(self) -> np.ndarray:
        """The view's picture at the output size, (H, W, 3) uint8 sRGB."""
        return self.target(self.plan.output)[..., :3]

    def save_png(self, path) -> None:
        from PIL import Image

        Image.fromarray(self.image()).save(path)
