"""What a debug view means, for people: the G-buffer overlay's tile names, the colour scale of the
heat maps and of the signed AO error with their ranges, and why a view is empty when it is.

No GL: the facts come from the frame (its plan, traits, settings and stats). `annotate` draws them
on a PNG with Pillow (`viewer render --view ...`); the window's panel shows the same `Legend`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# shaders/common/color.glsl heat(): the same polynomial fit (turbo-like), in float64.
_R4 = (0.13572138, 4.61539260, -42.66032258, 132.13108234)
_G4 = (0.09140261, 2.19418839, 4.84296658, -14.18503333)
_B4 = (0.10667330, 12.64194608, -60.58204836, 110.36276771)
_R2, _G2, _B2 = (-152.94239396, 59.28637943), (4.27729857, 2.82956604), (-89.90310912, 27.34824973)
OVERLAY_COLUMNS = 4


def heat_rgb(t) -> np.ndarray:
    """(..., 3) colours in [0, 1] of shaders/common/color.glsl heat(t)."""
    t = np.clip(np.asarray(t, np.float64), 0.0, 1.0)
    v4 = np.stack([np.ones_like(t), t, t * t, t ** 3], axis=-1)
    v2 = v4[..., 2:] * v4[..., 2:3]
    rgb = [v4 @ np.array(a) + v2 @ np.array(b) for a, b in ((_R4, _R2), (_G4, _G2), (_B4, _B2))]
    return np.clip(np.stack(rgb, axis=-1), 0.0, 1.0)


def signed_rgb(e) -> np.ndarray:
    """(..., 3) colours of the ao_error view for e in [-1, 1] (shaders/debug_view.frag)."""
    e = np.clip(np.asarray(e, np.float64), -1.0, 1.0)[..., None]
    red, blue, white = np.array([0.85, 0.1, 0.1]), np.array([0.1, 0.25, 0.9]), np.ones(3)
    return np.where(e > 0, white + (red - white) * e, white + (blue - white) * -e)


def overlay_tiles(size: tuple[int, int], count: int) -> list[tuple[int, int, int, int]]:
    """(x, y, w, h) of each G-buffer overlay tile, row 0 at the top of the image."""
    w, h = size
    rows = -(-count // OVERLAY_COLUMNS)
    tw, th = max(w // OVERLAY_COLUMNS, 1), max(h // rows, 1)
    return [((i % OVERLAY_COLUMNS) * tw, (i // OVERLAY_COLUMNS) * th, tw, th) for i in range(count)]


@dataclass
class Legend:
    title: str  # what the colours mean
    scale: str = ""  # "heat" (0..hi), "signed" (lo..hi), or "" (no colour bar)
    lo: float = 0.0
    hi: float = 1.0
    unit: str = ""
    empty: str = ""  # why the view shows nothing, where it does
    tiles: tuple = ()  # the overlay: ((name, (x, y, w, h)), ...) in output pixels


def legend_for(frame) -> Legend | None:
    """The legend of a rendered frame's view (viewer.render.renderer.Frame), or None for `final`."""
    from viewer.render.graph.views import overlay_views

    s = frame.settings
    view = s.render.view
    traits = frame.plan.traits
    punctual = traits.punctual_lights if traits is not None else 0
    moving = traits.moving if traits is not None else True
    no_lights = "" if punctual else "no point or spot lights in this scene: every pixel is 0 (the view is black)"
    if view == "lights":
        return Legend("light volumes covering each pixel", "heat", 0.0, float(s.debug.heat_max), "lights", no_lights)
    if view == "tiles":
        return Legend("lights binned into each 16x16 tile", "heat", 0.0, 4.0 * float(s.debug.heat_max), "lights",
                      no_lights)
    if view == "ao_error":
        r = float(s.debug.error_range)
        return Legend("SSAO minus ray-traced AO: red lighter (missed occlusion), blue darker", "signed", -r, r)
    if view == "velocity":
        empty = "" if moving else ("nothing moved since the previous frame: velocity is 0 everywhere (move the camera, "
                                   "play an animation, or render with --time T --shutter S)")
        return Legend(f"motion per pixel: hue is the direction, brightness the length up to "
                      f"{s.motion_blur.max_length:g} px", empty=empty)
    if view == "gbuffer":
        views = overlay_views()
        # Laid out at the render size, as the overlay pass lays them out, then scaled to the output.
        (rw, rh), (ow, oh) = frame.size, frame.output_size
        tiles = [(int(x * ow / rw), int(y * oh / rh), int(w * ow / rw), int(h * oh / rh))
                 for x, y, w, h in overlay_tiles((rw, rh), len(views))]
        return Legend("every target beside the final image", tiles=tuple((v.name, t) for v, t in zip(views, tiles)))
    return None


def annotate(image: np.ndarray, legend: Legend | None) -> np.ndarray:
    """The image with the legend drawn on it: tile names, a colour bar with its range, or the reason
    the view is empty. Small images get as much as fits."""
    if legend is None:
        return image
    from PIL import Image, ImageDraw, ImageFont

    img = Image.fromarray(np.ascontiguousarray(image[..., :3]))
    draw = ImageDraw.Draw(img)
    font = ImageFont.load_default()
    w, h = img.size

    def label(xy, text):
        box = draw.textbbox(xy, text, font=font)
        draw.rectangle((box[0] - 2, box[1] - 1, box[2] + 2, box[3] + 1), fill=(0, 0, 0))
        draw.text(xy, text, fill=(255, 255, 255), font=font)

    for name, (x, y, tw, th) in legend.tiles:
        label((x + 3, y + 2), name)
    if legend.scale and w >= 64 and h >= 32:
        bw, bh = min(256, w - 16), 10
        x0, y0 = w - bw - 8, h - bh - 22
        t = (np.arange(bw) + 0.5) / bw
        rgb = heat_rgb(t) if legend.scale == "heat" else signed_rgb(2.0 * t - 1.0)
        bar = np.repeat((rgb * 255 + 0.5).astype(np.uint8)[None], bh, axis=0)
        img.paste(Image.fromarray(bar), (x0, y0))
        draw.rectangle((x0 - 1, y0 - 1, x0 + bw, y0 + bh), outline=(255, 255, 255))
        if draw.textlength(legend.title, font=font) <= bw:
            label((x0 + bw - draw.textlength(legend.title, font=font), y0 - 14), legend.title)
        unit = f" {legend.unit}" if legend.unit else ""
        label((x0, y0 + bh + 3), f"{legend.lo:g}")
        right = f"{legend.hi:g}{unit}" + (" or more" if legend.scale == "heat" else "")
        label((x0 + bw - draw.textlength(right, font=font), y0 + bh + 3), right)
    if legend.empty:
        import textwrap

        per_line = max(int((w - 16) / max(draw.textlength("x", font=font), 1.0)), 8)
        draw.multiline_text((8, 6), textwrap.fill(legend.empty, per_line), fill=(255, 255, 255), font=font)
    return np.asarray(img)
