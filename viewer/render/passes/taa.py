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
where the point was off screen, where the previous frame's depths where the point was do not
overlap the depths it and its neighbours had then (disocclusion; the previous frame's view depth
is kept for it, PREVIOUS_DEPTH), and where it is not finite.

What it costs: the resolve runs only where it can change the picture. A first draw marks the
pixels where the current frame's luma varies by aa.taa_skip_contrast or more over the texels the
resolve reads (the clip box is narrower than that elsewhere, so the resolve would stay within
about that of the current sample); the resolve is depth-tested to the marked pixels, the only
saving software GL makes (a depth test, not a branch). The other pixels keep the current sample:
at render scale 1 the frame is copied into the history (a blit) and the tone map's encoded copy
of it into the picture, so that the first draw writes only the mark; below it the first draw
writes the sample as history and picture. While orbiting demo:atrium 13 % of the pixels are
resolved (26 % of llvmpipe's 4 x 4 blocks); `viewer bench filters` times the pass against SMAA.
"""

from __future__ import annotations

import json
import math

import numpy as np

from viewer.render.gpu.bindings import linear
from viewer.render.graph.framegraph import Pass, Stage
from viewer.render.graph.fullscreen import DepthMask, draw_fullscreen
from viewer.render.graph.registry import register_pass
from viewer.render.graph.targets import OUTPUT_SIZE, TargetDesc
from viewer.render.passes.tonemap import DISPLAY_COPY, display_copy

HISTORY = ("taa_history_0", "taa_history_1")  # ping-pong: one read, the other written
PREVIOUS_DEPTH = "taa_prev_vdepth"  # the last resolved frame's view depth (its render size, at the origin)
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
        self._last_jitter = (0.0, 0.0)  # the last resolved frame's jitter (its depth, PREVIOUS_DEPTH, is jittered)
        self._last_render_size = None  # and its render size, where PREVIOUS_DEPTH holds its depth (None: it does not)

    def targets(self, settings, traits):
        # Half floats, the tone map's format: at render scale 1 the frame is copied into the
        # history as it is (linear display values in [0, 1], where they keep 11 bits).
        history = TargetDesc(4, "f2", relative_to=OUTPUT_SIZE, persistent=True)
        # The previous depth is kept at the output size too (a render size below it fills a corner),
        # so that a change of render size (dynamic resolution) keeps it.
        previous_depth = TargetDesc(1, "f4", relative_to=OUTPUT_SIZE, persistent=True)
        return {HISTORY[0]: history, HISTORY[1]: history, PREVIOUS_DEPTH: previous_depth,
                "taa_out": TargetDesc(4, "f1", relative_to=OUTPUT_SIZE),
                "taa_mask_depth": TargetDesc(1, "f4", depth=True, relative_to=OUTPUT_SIZE)}

    def io(self, settings):
        state = HISTORY + (PREVIOUS_DEPTH,)
        return ("@final", "vdepth") + state, state + ("taa_out", "taa_mask_depth")

    def traits_io(self, traits, settings):
        reads = (("velocity",) if traits.moving else ()) + ((DISPLAY_COPY,) if display_copy(settings, traits) else ())
        return reads, ()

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
        skip = settings.aa.taa_skip_contrast
        where = f", resolved where the luma varies by {skip:g} or more" if skip > 0 else ", resolved everywhere"
        return f"aa.mode = taa: history at the output size, {motion}{scale}{where}"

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
        textures = tuple(pool.texture(h).glo for h in HISTORY + (PREVIOUS_DEPTH,))  # a re-allocation empties them
        valid = self._history_valid(frame, textures)
        # The first frames after a reset are averaged with equal weights (1 / age), then the
        # history keeps 1 - alpha: a new view converges as fast as refinement would start it.
        self._age = self._age + 1 if valid else 0
        a = frame.settings.aa
        prev = frame.motion.previous_camera if frame.motion is not None else None
        delta = frame.camera.position - prev.position if prev is not None else np.zeros(3)
        prev_forward = prev.forward if prev is not None else frame.camera.forward
        moving = "velocity" in frame.current_step.reads
        current = frame.alias("final")
        inputs = {"u_current": current, "u_vdepth": "vdepth", "u_prev_vdepth": PREVIOUS_DEPTH,
                  "u_history": linear(source)}
        if moving:
            inputs["u_velocity"] = "velocity"
        (w, h), (ow, oh) = frame.size, frame.output_size
        defines = {"HAS_VELOCITY": 1} if moving else {}
        uniforms = {"u_render_size": (float(w), float(h)), "u_output_size": (float(ow), float(oh)),
                    "u_jitter": tuple(float(v) for v in frame.camera.jitter), "u_prev_jitter": self._last_jitter,
                    "u_prev_render_size": tuple(float(v) for v in (self._last_render_size or (w, h))),
                    "u_prev_depth_valid": 1.0 if self._last_render_size is not None else 0.0,
                    "u_alpha": max(float(a.taa_alpha), 1.0 / (self._age + 1)),
                    "u_motion_alpha": float(a.taa_motion_alpha), "u_clip_gamma": float(a.taa_clip),
                    "u_history_valid": 1.0 if valid else 0.0,
                    "u_cam_delta": tuple(float(v) for v in delta),
                    "u_prev_forward": tuple(float(v) for v in prev_forward),
                    "u_depth_tolerance": DEPTH_TOLERANCE, "u_sharpen": float(a.taa_sharpen),
                    "u_skip_contrast": float(a.taa_skip_contrast)}
        mask = self._classify(frame, defines, inputs, uniforms, target) if a.taa_skip_contrast > 0.0 else None
        draw_fullscreen(frame, "taa.frag", defines=defines, inputs=inputs, outputs=(target, "taa_out"),
                        uniforms=uniforms, mask=mask)
        # The next frame's previous depth; a render size above the output size would not fit (the
        # next frame then skips the depth test, and the clip box alone keeps ghosts away).
        fits = w <= ow and h <= oh
        if fits:
            pool.ctx.copy_framebuffer(pool.framebuffer((PREVIOUS_DEPTH,)), pool.framebuffer(("vdepth",)))
        self._parity = 1 - self._parity
        self._last_jitter = tuple(float(v) for v in frame.camera.jitter)
        self._last_render_size = (w, h) if fits else None
        frame.stats["taa_history"] = "kept" if valid else "reset"

    def _classify(self, frame, defines, inputs, uniforms, target) -> DepthMask:
        """The current sample as the picture (and history) where the resolve would change it
        little; the other pixels marked (depth 1) for the resolve. Returns the mask it draws with."""
        pool = frame.pool
        # At render scale 1 the sample is the frame's own pixel: copies put it into the history and,
        # from the tone map's encoded copy, into the picture (unless a filter came between).
        copied = display_copy(frame.settings, frame.plan.traits) and inputs["u_current"] == "ldr"
        if copied:
            pool.ctx.copy_framebuffer(pool.framebuffer((target,)), pool.framebuffer((inputs["u_current"],)))
            pool.ctx.copy_framebuffer(pool.framebuffer(("taa_out",)), pool.framebuffer((DISPLAY_COPY,)))
        draw_fullscreen(frame, "taa.frag", defines={**defines, "CLASSIFY": 1, **({} if copied else {"WRITE_HISTORY": 1})},
                        inputs=inputs, outputs=() if copied else (target, "taa_out"),
                        write_depth="taa_mask_depth", uniforms=uniforms)
        return DepthMask("taa_mask_depth", "<", 0.5)
