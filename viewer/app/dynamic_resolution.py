"""Dynamic resolution: the render size follows the frame time, in the spirit of Filament's
DynamicResolutionOptions. No window or GL here: frame times in, a scale out.

While the view moves, the scene is rendered at `scale` of the window per axis and the present
pass upsamples it. The controller takes the median of the last frame intervals (one slow frame
does not move it), assumes the cost of a frame grows with its pixels (scale squared), and steps
towards the scale that would meet the target with some margin (at once when two frames in a row
take more than twice the target). A dead band keeps it still when
the frame time is near the target, scales are multiples of `step` (every change reallocates the
targets), and after a change it waits for fresh measurements. When the view stops, the next
frame is full size (then refinement takes over).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


@dataclass
class DynamicResolution:
    target_ms: float = 33.0
    min_scale: float = 0.25  # model-viewer's floor
    max_scale: float = 1.0
    history: int = 7  # frames in the median
    aim: float = 0.9  # aim below the target, so that noise does not push it over
    low: float = 0.75  # dead band: no change while the median is within [low, 1] x target
    step: float = 1.0 / 32.0
    scale: float = 1.0
    _samples: list = field(default_factory=list)

    def update(self, frame_ms: float, moving: bool) -> float:
        """The scale for the next frame, given the last frame's interval and whether the view moves."""
        if not moving:
            self._samples.clear()
            self.scale = self.max_scale
            return self.scale
        self._samples.append(float(frame_ms))
        del self._samples[:-self.history]
        far_over = len(self._samples) >= 2 and min(self._samples[-2:]) > 2.0 * self.target_ms
        if len(self._samples) < self.history and not far_over:
            return self.scale  # fresh measurements at this scale first (unless far too slow: act now)
        median = float(np.median(self._samples))
        if self.low * self.target_ms <= median <= self.target_ms:
            return self.scale
        wanted = self.scale * math.sqrt(self.aim * self.target_ms / max(median, 1e-6))
        wanted = min(max(round(wanted / self.step) * self.step, self.min_scale), self.max_scale)
        if wanted != self.scale:
            self.scale = wanted
            self._samples.clear()
        return self.scale

    def render_size(self, output_size: tuple[int, int]) -> tuple[int, int]:
        w, h = output_size
        return max(1, int(round(w * self.scale))), max(1, int(round(h * self.scale)))


# What a moving frame below full resolution leaves out (render.moving_effects = reduced), each
# with the ms it took of demo:atrium's moving frame at the 0.25 floor (1280x720 window, fenced,
# two llvmpipe cores; every optional effect off: 57 ms, the default 109 ms):
# - AA, 10.5 ms (edge mask and FXAA): the present pass's bilinear upscale of a quarter-size frame
#   smooths more than AA does (aa.mode = taa stays: it is the AA for a moving view);
# - motion blur, 12.3 ms: the camera's own orbit, drawn anew 30 times a second;
# - SSAO, 15.2 ms (AO, blur, upsample);
# bloom (8.4 ms) and shadows (4 ms, the scene-wide map kept) stay: a glow or a shadow that
# vanished while turning would be a larger change of the picture than the AO's. The still frame
# brings everything back (and refines it), and `viewer bench frame` measures the moving picture
# against it.
REDUCED_WHILE_MOVING = ("aa", "motion_blur", "ssao")


def settings_at_scale(settings, scale: float):
    """The settings of a frame drawn at `scale` of the window. Below full resolution (the view
    moves and the scene is too slow for the target at full size) the AO guard band is off: it is
    one more depth pass over 1.69 times the frame's pixels, and what it adds, occluders just off
    screen, the full-resolution frame brings back when the view stops. (A moving view that keeps
    scale 1 keeps the band: that frame meets the target with it. The pass is about 3 % of the
    atrium's full-size frame, too little for the controller's pixel model to swing on.) With
    render.moving_effects = reduced the effects of REDUCED_WHILE_MOVING are off too."""
    if scale >= 1.0:
        return settings
    reduced = settings.copy()
    reduced.ssao.guard_band = 0.0
    if settings.render.moving_effects == "reduced":
        for group in left_out_while_moving(settings, scale):
            getattr(reduced, group).switch_off()
    return reduced


def left_out_while_moving(settings, scale: float) -> tuple[str, ...]:
    """The effects a frame at `scale` leaves out that the settings turn on (for the panel).
    Temporal AA stays: it is the AA made for a moving view, and resolves the frame up to the window."""
    if scale >= 1.0 or settings.render.moving_effects != "reduced":
        return ()
    on = {"aa": settings.aa.mode not in ("none", "taa"), "motion_blur": settings.motion_blur.enabled,
          "ssao": settings.ssao.enabled}
    return tuple(g for g in REDUCED_WHILE_MOVING if on[g])
