"""Temporal antialiasing with upsampling (`aa.mode = taa`, shaders/taa.frag).

Every frame the renderer moves the projection by the next Halton (2, 3) sub-pixel offset
(viewer/render/graph/jitter.py); this pass resolves the jittered frame against the history, the
previous resolves reprojected along the velocity target, and keeps the history at the **output**
size: a frame rendered below it (dynamic resolution) is resolved up to it.

Where it sits in the frame graph: on the displayed image, after tone mapping, and so after bloom
and motion blur, in place of the single-frame AA passes.
- The history is at the output size, everything before it at the render size: placed earlier,
  bloom, motion blur and tone mapping would have to run at the output size too.
- The neighbourhood clip works on what is shown (YCoCg of the display values), where a step of
  the clip box is a step the eye sees; in HDR a highlight's box would be orders of magnitude wide.
- Bloom is a wide blur of bright light: a sub-pixel jitter moves it by nothing, so it needs no
  temporal filter and is drawn per frame as it would be without TAA. Motion blur blurs along the
  same velocity that reprojects the history, so the blurred streak is where the history expects it
  and the clip box holds it (tests/test_taa.py checks both).
Still frames do not use it: refinement averages the jittered frames with equal weights, which
converges to the supersampled image (TAA's exponential history would stop at ~2/alpha frames).

The history is rejected (the current frame alone is shown) after a reset: the first frame, a new
scene, output size or settings, a frame that does not follow the last one this pass resolved
(refinement or another view came between), a camera cut (the view turned by more than
CUT_DEGREES, or the projection changed), or `Renderer.reset_history()`. Per pixel it is rejected
where the point was off screen, where the depth the history saw there does not hold the depth this
point had (disocclusion), and where it is not finite.
"""

from __future__ import annotations

import json
import math

import numpy as np

from viewer.render.gpu.bindings import linear
from viewer.render.graph.framegraph import Pass, Stage
from viewer.render.graph.fullscreen import draw_fullscreen
from viewer.render.graph.registry import register_pass
from viewer.render.graph.targets import OUTPUT_SIZE, TargetDesc

HISTORY = ("taa_history_0", "taa_history_1")  # ping-pong: one read, the other written
CUT_DEGREES = 45.0  # a view that turned further than this since the last frame starts a new history
DEPTH_TOLERANCE = 0.05  # relative difference of the predicted and the stored depth that is one surface
HISTORY_NEUTRAL_GROUPS = ("profile", "debug", "plan")  # settings that do not change the image


@register_pass
class TemporalAAPass(Pass):
    name = "taa"
    summary = "temporal AA: the jittered frame resolved with the reprojected history, at the output size"
    order = Stage.LDR_EFFECTS + 20

    def __init__(self):
        self._parity = 0  # which history target holds the last resolve
        self._key = None  # what the history was made of (see _history_valid)
        self._last_frame = None  # the renderer's frame number of the last resolve
        self._textures = None  # the history textures' GL names (a re-allocation empties them)
        self.reset_requested = False
        self._age = 0  # frames resolved since the history was last reset

    def targets(self, settings, traits):
        history = TargetDesc(4, "f4", relative_to=OUTPUT_SIZE, persistent=True)
        return {HISTORY[0]: history, HISTORY[1]: history, "taa_out": TargetDesc(4, "f1", relative_to=OUTPUT_SIZE)}

    def io(self, settings):
        return ("@final", "vdepth") + HISTORY, HISTORY + ("taa_out",)

    def traits_io(self, traits, settings):
        return (("velocity",) if traits.moving else ()), ()

    def publish(self, settings):
        return {"final": "taa_out"}

    def disabled(self, settings):
        if settings.aa.mode != "taa":
            return f"aa.mode = {settings.aa.mode}"
        return None

    def not_needed(self, traits, settings):
        return "the still frame is supersampled by refinement instead" if traits.refining else None

    def why_runs(self, traits, settings):
        scale = "" if not traits.upscaled else f", resolved up from render scale {traits.render_scale:.2f}"
        motion = "reprojected along the velocity target" if traits.moving else "nothing moved: the history stays in place"
        return f"aa.mode = taa: history at the output size, {motion}{scale}"

    # ---- history validity -------------------------------------------------------------
    def _view_key(self, frame) -> tuple:
        settings = {k: v for k, v in frame.settings.to_dict().items() if k not in HISTORY_NEUTRAL_GROUPS}
        cam = frame.camera.camera
        return (id(frame.scene), frame.output_size, json.dumps(settings, sort_keys=True), cam.orthographic,
                round(float(cam.fov_y), 6), frame.camera.near, frame.camera.far)

    def _cut(self, frame) -> bool:
        """The camera turned so far since the last frame that little of the history can be reused."""
        prev = frame.motion.previous_camera if frame.motion is not None else None
        if prev is None:
            return False
        cos = float(np.dot(prev.forward, frame.camera.forward))
        return cos < math.cos(math.radians(CUT_DEGREES))

    def _history_valid(self, frame, textures) -> bool:
        key = self._view_key(frame)
        valid = (not self.reset_requested and key == self._key and self._last_frame == frame.frame_number - 1
                 and textures == self._textures and not self._cut(frame))
        self._key, self._textures, self.reset_requested = key, textures, False
        self._last_frame = frame.frame_number
        return valid

    def execute(self, frame) -> None:
        pool = frame.pool
        source, target = HISTORY[self._parity], HISTORY[1 - self._parity]
        textures = tuple(pool.texture(h).glo for h in HISTORY)
        valid = self._history_valid(frame, textures)
        # The first frames after a reset are averaged with equal weights (1 / age), then the
        # history keeps 1 - alpha: a new view converges as fast as refinement would start it.
        self._age = self._age + 1 if valid else 0
        a = frame.settings.aa
        prev = frame.motion.previous_camera if frame.motion is not None else None
        delta = frame.camera.position - prev.position if prev is not None else np.zeros(3)
        prev_forward = prev.forward if prev is not None else frame.camera.forward
        moving = "velocity" in frame.current_step.reads
        inputs = {"u_current": frame.alias("final"), "u_vdepth": "vdepth", "u_history": linear(source)}
        if moving:
            inputs["u_velocity"] = "velocity"
        (w, h), (ow, oh) = frame.size, frame.output_size
        draw_fullscreen(frame, "taa.frag", defines={"HAS_VELOCITY": 1} if moving else {},
                        inputs=inputs, outputs=(target, "taa_out"),
                        uniforms={"u_render_size": (float(w), float(h)), "u_output_size": (float(ow), float(oh)),
                                  "u_jitter": tuple(float(v) for v in frame.camera.jitter),
                                  "u_alpha": max(float(a.taa_alpha), 1.0 / (self._age + 1)),
                                  "u_motion_alpha": float(a.taa_motion_alpha), "u_clip_gamma": float(a.taa_clip),
                                  "u_history_valid": 1.0 if valid else 0.0,
                                  "u_cam_delta": tuple(float(v) for v in delta),
                                  "u_prev_forward": tuple(float(v) for v in prev_forward),
                                  "u_depth_tolerance": DEPTH_TOLERANCE, "u_sharpen": float(a.taa_sharpen)})
        self._parity = 1 - self._parity
        frame.stats["taa_history"] = "kept" if valid else "reset"
