"""What every pass's `execute` receives: the frame's GL context, targets, scene on the GPU, camera,
settings, pose, lights and plan."""

from __future__ import annotations

from dataclasses import dataclass, field

import moderngl
import numpy as np

from viewer.render.camera import FrameCamera
from viewer.render.gpu.gpu_scene import GpuScene
from viewer.render.gpu.shaders import ShaderLibrary
from viewer.render.graph.targets import TargetPool
from viewer.scene.pose import Pose


@dataclass
class MotionState:
    """The previous frame, as the velocity target and temporal AA need it: the previous camera's
    unjittered clip matrix relative to the current camera position, the previous pose, and the
    previous camera itself (TAA predicts the depth it saw a point at)."""

    previous_view_proj_rel: np.ndarray
    previous_pose: Pose
    camera_moved: bool
    previous_camera: FrameCamera | None = None


@dataclass
class FrameContext:
    ctx: moderngl.Context
    shaders: ShaderLibrary
    pool: TargetPool
    gpu: GpuScene
    camera: FrameCamera
    settings: object
    light_records: np.ndarray  # (K, 16) float32, camera-relative, frustum-culled
    pose: Pose  # the scene at this time
    time: float
    size: tuple[int, int]  # the render size
    screen: object  # fullscreen.ScreenResources: full-screen draws and 1x1 stand-in textures
    lighting: object  # lighting_inputs.LightingInputs: what lighting passes bind
    inputs: dict = field(default_factory=dict)
    directional: list = field(default_factory=list)  # directional lights at this time
    motion: MotionState | None = None
    live: set = field(default_factory=set)  # the targets this frame's plan keeps alive
    stats: dict = field(default_factory=dict)
    plan: object = None  # the frame's framegraph.Plan
    resources: dict = field(default_factory=dict)  # GPU buffers a pass shares with later passes this frame
    output_size: tuple[int, int] | None = None
    current_step: object = None  # the framegraph.PlanStep being executed
    refine_index: int = 0  # refinement: how many jittered frames came before this one (0: a new image)
    refine_complete: bool = False  # refinement: every frame is in the sum already; this one adds nothing
    refining: bool = False  # a still frame being refined (render(refine=True))
    refine_frames: int = 0  # refinement: the frames a still image takes (render.refine_frames)
    sample_index: int = 0  # which frame of a sequence this is (refinement or TAA): sampled effects draw new samples
    present_into: moderngl.Framebuffer | None = None  # where the present pass draws, if not its target
    environment: object = None  # viewer.scene.environment.Environment: the distant light
    frame_number: int = 0  # the renderer's count of frames before this one (TAA: is the history the last frame's?)

    def terms_on(self, pass_name: str) -> tuple[str, ...]:
        """The optional terms the plan keeps for a pass (Pass.terms)."""
        return self.plan.step(pass_name).terms_on if self.plan is not None else ()

    def target_or(self, name: str | None, fallback: str = "black") -> moderngl.Texture:
        """A target of this frame, or a 1x1 stand-in when no running pass produced it."""
        return self.pool.texture(name) if name and self.pool.has(name) else self.screen.fallback(fallback)

    def alias(self, name: str) -> str | None:
        """The target that the pass being executed reads as "@name" (its `io`), if a running pass
        wrote it this frame; None otherwise (nothing published it, or its writer did not run)."""
        target = self.current_step.aliases.get(name) if self.current_step is not None else None
        return target if self.plan is not None and target in self.plan.targets else None

    @property
    def scene(self):
        return self.gpu.scene
