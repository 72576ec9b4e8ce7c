"""One typed settings tree, shared by the CLI (--set), JSON files, the panel and tests.

Every leaf is a dataclass field whose metadata says what values it takes (choices, or a
min/max range) and one line of help. `walk()` lists the leaves in order, which is what the
panel is generated from, and `apply_override("ssao.samples=16")` parses a value by the
field's type. Bad keys and values raise SettingsError with a one-line message.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator

from viewer.errors import SettingsError
from viewer.render.graph import views


def option(default, help: str, *, choices=None, lo=None, hi=None, log=False, check=None):
    """A settings leaf: default, help text, allowed choices (a tuple, or a function that returns
    one) or [lo, hi] range (log: the panel's slider is logarithmic); `check(value)` may refuse a
    value with a SettingsError of its own (e.g. a file that cannot be read)."""
    if choices is not None and not callable(choices):
        choices = tuple(choices)
    meta = {"help": help, "choices": choices, "min": lo, "max": hi, "log": log, "check": check}
    return field(default=default, metadata=meta)


_GROUPS: dict[str, type] = {}  # name -> dataclass of its leaves, in the order the panel shows them


def settings_group(name: str):
    """Class decorator: a dataclass of `_opt` leaves becomes the settings group `name` of every
    Settings made from now on (a pass module can declare its own group this way). A group with a
    `switch_off()` method is a filter: `without_filters` turns it off."""

    def register(cls: type) -> type:
        _GROUPS[name] = cls
        return cls

    return register


def remove_settings_group(name: str) -> None:
    _GROUPS.pop(name, None)


def _view_names() -> tuple[str, ...]:
    return views.view_names()


@settings_group("render")
@dataclass
class RenderSettings:
    view: str = option("final", "what the frame shows: the lit image or one debug view", choices=_view_names)
    exposure: float = option(1.0, "linear exposure multiplier before tone mapping", lo=1e-6, hi=1e6, log=True)
    tonemap: str = option("aces", "tone-mapping operator (neutral: Khronos PBR Neutral, the Khronos Sample Viewer's)",
                          choices=("aces", "reinhard", "none", "neutral"))
    background: tuple = option((0.55, 0.70, 0.90), "linear HDR colour where no geometry is")
    refine_frames: int = option(64, "still-frame refinement: while nothing changes, up to this many frames are "
                                "averaged, each with a new sub-pixel position (Halton 2, 3: N frames are N x "
                                "supersampling) and new samples of whatever is sampled (0: off)", lo=0, hi=4096)
    moving_effects: str = option("reduced", "the window while the view moves below full resolution: reduced = no AA "
                                 "(temporal AA stays), motion blur or SSAO (they cost the moving frame about as much as "
                                 "everything else on software GL; the still frame brings them back); all = every "
                                 "effect as set",
                                 choices=("reduced", "all"))
    refine_subpixel: bool = option(True, "still frames move the sub-pixel position (off: every still frame samples "
                                   "the pixel centre and only the sampled lighting converges; for measuring it)")


BUILT_IN_ENVIRONMENTS = ("auto", "studio", "uniform")


def _check_environment(value: str) -> None:
    """A built-in name, or an environment file that can be read (one line naming it if not)."""
    if value not in BUILT_IN_ENVIRONMENTS:
        from viewer.scene.environment import load_file

        load_file(value)


@settings_group("lighting")
@dataclass
class LightingSettings:
    technique: str = option("volumes", "how point and spot lights are shaded: light volumes, tiled (compute-binned), "
                          "or forward (every light for every fragment)", choices=("volumes", "tiled", "forward"))
    ambient: bool = option(True, "ambient (hemispherical) light")
    directional: bool = option(True, "directional lights in the screen pass")
    punctual: bool = option(True, "point and spot lights")
    intensity_scale: float = option(1.0, "multiplier on every light's intensity", lo=1e-6, hi=1e6, log=True)
    hdr_clamp: float = option(
        60000.0, "largest HDR value one light (or the screen pass) adds to a pixel", lo=1.0, hi=65504.0, log=True
    )
    environment: str = option("auto", "distant light (image-based): auto = studio for files and the ambient colour "
                              "for demos; studio (built in), uniform (the scene's ambient colour), or a .hdr/.exr path",
                              check=_check_environment)
    environment_intensity: float = option(1.0, "multiplier on the environment's radiance", lo=0.0, hi=1e4)
    environment_rotation: float = option(0.0, "the environment's turn about +Y, degrees", lo=-360.0, hi=360.0)
    environment_background: bool = option(False, "draw the environment where no geometry is (else render.background)")
    environment_blur: float = option(0.0, "blur of the drawn background, as a GGX roughness", lo=0.0, hi=1.0)
    environment_samples: int = option(8, "still frames: GGX importance samples of the environment's specular light "
                                      "per refinement frame, so that the still picture converges to the integral "
                                      "rather than the split sum (0: the split sum throughout)", lo=0, hi=64)


@settings_group("shadows")
@dataclass
class ShadowSettings:
    enabled: bool = option(True, "shadow map for the strongest directional light")
    map_size: int = option(1536, "texels per side of each cascade", lo=64, hi=8192)
    cascades: int = option(0, "splits of the view depth, each with its own map; 0 = automatic (1 to 4, by the "
                           "scene's depth range)", lo=0, hi=4)
    filter: str = option("pcf3", "none: one nearest comparison; bilinear: one hardware 2x2 comparison; pcf3 / pcf4: "
                         "4 / 9 bilinear comparisons over 3x3 / 4x4 texels", choices=("none", "bilinear", "pcf3", "pcf4"))
    slope_bias: float = option(2.0, "depth bias in texels per unit of the receiver's slope to the light", lo=0.0, hi=64.0)
    normal_offset: float = option(1.0, "receivers are looked up this many texels out along their normal", lo=0.0, hi=16.0)


@settings_group("animation")
@dataclass
class AnimationSettings:
    speed: float = option(1.0, "animation time per second of wall time (Space pauses)", lo=0.0, hi=10.0)


@settings_group("ssao")
@dataclass
class SSAOSettings:
    enabled: bool = option(True, "screen-space ambient occlusion")
    method: str = option("gtao", "hemisphere: classic kernel of points; gtao: horizon-based (Jimenez et al. 2016)",
                       choices=("hemisphere", "gtao"))
    samples: int = option(16, "depth samples per pixel (gtao: slices x steps x 2 sides)", lo=1, hi=64)
    radius: float = option(0.0, "world-space radius R; 0 = automatic, a fraction of the scene's size", lo=0.0, hi=1e9)
    bias: float = option(0.02, "an occluder must rise this fraction of R above the tangent plane", lo=0.0, hi=0.5)
    layers: int = option(1, "depth layers GTAO marches: 2 adds the nearest surface behind each pixel's (one more "
                         "depth pass), which holds occluders the first layer hides", lo=1, hi=2)
    guard_band: float = option(0.15, "GTAO also reads depth beyond the screen: the frame grown by this fraction on every "
                               "side (one more depth pass), for occluders just off screen; 0 = off. The window turns it "
                               "off while it draws below full resolution", lo=0.0, hi=0.5)
    power: float = option(1.25, "the screen-space estimate raised to this power (XeGTAO's final value power): > 1 "
                          "darkens what screen space sees too little of; fitted by viewer bench ao --tune", lo=0.25, hi=4.0)
    intensity: float = option(1.0, "1 - intensity x occlusion; 0 turns AO off", lo=0.0, hi=4.0)
    blur: bool = option(True, "depth- and normal-aware 4x4 blur of the raw AO")
    resolution: str = option("auto", "AO resolution: half or full, with a depth-aware upsample to every pixel from "
                             "half; auto = half on software GL (llvmpipe), full on a GPU", choices=("auto", "full", "half"))
    direct: bool = option(False, "look-dev: AO also scales direct light, not only ambient")
    baked: bool = option(False, "a still scene's AO ray-traced once into a lightmap (Embree, cached on disk) and used "
                         "instead of screen-space AO; an animated scene keeps screen-space AO")
    baked_texels: float = option(20.0, "baked AO: lightmap texels per AO radius R (bake time grows with its square)",
                                 lo=1.0, hi=64.0)

    def switch_off(self) -> None:
        self.enabled = False


@settings_group("bloom")
@dataclass
class BloomSettings:
    enabled: bool = option(True, "glow: bright light and emission bleed into their surroundings")
    threshold: float = option(1.0, "HDR brightness (after exposure) where the bright pass starts", lo=0.0, hi=1e4)
    knee: float = option(0.2, "soft knee: the threshold blends in over this range", lo=0.0, hi=1e4)
    intensity: float = option(0.06, "how much of the blurred bright pass is added", lo=0.0, hi=10.0)
    levels: int = option(6, "downsample levels: the glow's radius doubles with each", lo=1, hi=10)

    def switch_off(self) -> None:
        self.enabled = False


@settings_group("aa")
@dataclass
class AASettings:
    mode: str = option("mask", "fxaa: luma-edge AA everywhere (FXAA 3.11); mask: only on geometric edges found in "
                     "the G-buffer, so textures stay sharp; smaa: SMAA 1x (luma edges, shapes, area texture); taa: "
                     "temporal AA, a new sub-pixel jitter every frame resolved with the history at the output size "
                     "(needs frames: one frame alone is not antialiased)",
                     choices=("none", "fxaa", "mask", "smaa", "taa"))
    taa_alpha: float = option(0.1, "taa: the current frame's share of each resolved pixel (the rest is history)",
                              lo=0.01, hi=1.0)
    taa_motion_alpha: float = option(0.5, "taa: the current frame's share where the history is resampled half-way "
                                     "between its texels (motion of half a pixel), where resampling blurs it most",
                                     lo=0.01, hi=1.0)
    taa_clip: float = option(1.0, "taa: history is clipped to the current neighbourhood's mean +- this many standard "
                             "deviations (YCoCg variance clipping); 0: no clip, to see what it keeps away", lo=0.0,
                             hi=8.0)
    taa_sharpen: float = option(0.15, "taa: strength of the light sharpen of the resolved image (0: none)", lo=0.0,
                                hi=1.0)
    taa_skip_contrast: float = option(0.02, "taa: where the current frame's perceptual luma varies by less than this over "
                                      "the resolve's taps, its sample is kept as it is (the resolve would change it by "
                                      "about that or less) and the resolve is not run (0: resolve every pixel)",
                                      lo=0.0, hi=1.0)
    smaa_threshold: float = option(0.1, "smaa: luma step (of the sRGB-encoded image) that counts as an edge", lo=0.01,
                                   hi=0.5)
    depth_edge: float = option(0.05, "mask: relative depth step that counts as an edge", lo=1e-4, hi=1.0)
    normal_edge: float = option(0.5, "mask: normals that differ more (cosine below this) make an edge", lo=-1.0, hi=1.0)

    def switch_off(self) -> None:
        self.mode = "none"


@settings_group("motion_blur")
@dataclass
class MotionBlurSettings:
    enabled: bool = option(True, "blur moving things along their screen velocity (McGuire et al. 2012)")
    samples: int = option(8, "samples along the velocity", lo=1, hi=64)
    max_length: float = option(32.0, "longest blur in pixels", lo=1.0, hi=256.0)

    def switch_off(self) -> None:
        self.enabled = False


@settings_group("materials")
@dataclass
class MaterialSettings:
    textures: bool = option(True, "sample material textures (off: factors only)")
    normal_maps: bool = option(True, "perturb shading normals with normal maps")
    anisotropy: float = option(1.0, "anisotropic filtering (cheap on GPUs, doubles the G-buffer pass on llvmpipe)", lo=1.0, hi=16.0)
    spec_gloss_diffuse: str = option("extension", "specular-glossiness diffuse: extension = diffuse x (1 - max(specular)) as "
                                     "the extension defines it; sample-viewer = the diffuse alone, as the Khronos Sample "
                                     "Viewer (1.1) draws it", choices=("extension", "sample-viewer"))
    feature_mask: bool = option(True, "light the pixels of materials with extensions and those without in two programs, "
                                "split by a stencil bit the G-buffer pass writes (off: one program pays for the "
                                "features on every pixel)")


@settings_group("gbuffer")
@dataclass
class GBufferSettings:
    depth: str = option("reversed", "depth buffer: reversed = 32-bit float, near at 1 (precise at any near/far); "
                      "standard = 24-bit, near at -1 (see viewer bench precision)", choices=("reversed", "standard"))
    position_target: bool = option(False, "also write world position to an RGBA32F target (precision study)")


@settings_group("debug")
@dataclass
class DebugSettings:
    heat_max: float = option(16.0, "light count shown as the hottest colour in the lights view", lo=1.0, hi=4096.0)
    error_range: float = option(0.25, "AO difference shown at full red or blue in the ao_error view", lo=1e-3, hi=1.0)


@settings_group("plan")
@dataclass
class PlanSettings:
    prune: bool = option(True, "skip passes the scene does not need or the output does not consume")


@settings_group("profile")
@dataclass
class ProfileSettings:
    fence: bool = option(False, "time each pass on its own: fence it with finish() (software GL; costs 3-7 % of a "
                       "frame). Off: only whole frames are timed. viewer render --stats turns it on")


class Settings:
    """The whole tree: one attribute per registered group (`settings.ssao.samples`)."""

    render: RenderSettings
    lighting: LightingSettings
    shadows: ShadowSettings
    animation: AnimationSettings
    ssao: SSAOSettings
    bloom: BloomSettings
    aa: AASettings
    motion_blur: MotionBlurSettings
    materials: MaterialSettings
    gbuffer: GBufferSettings
    debug: DebugSettings
    plan: PlanSettings
    profile: ProfileSettings

    def __init__(self):
        for name, cls in _GROUPS.items():
            setattr(self, name, cls())

    def group_names(self) -> list[str]:
        return list(vars(self))

    def __eq__(self, other) -> bool:
        return isinstance(other, Settings) and self.to_dict() == other.to_dict()

    def __repr__(self) -> str:
        return f"Settings({self.to_dict()})"

    def copy(self) -> "Settings":
        return copy.deepcopy(self)

    # ---- dictionary / JSON form -------------------------------------------------------
    def to_dict(self) -> dict:
        return {name: _group_to_dict(getattr(self, name)) for name in self.group_names()}

    @classmethod
    def from_dict(cls, data: dict, source: str = "settings") -> "Settings":
        s = cls()
        s.update(data, source)
        return s

    def update(self, data: dict, source: str = "settings") -> None:
        if not isinstance(data, dict):
            raise SettingsError("expected a JSON object of settings groups", source)
        for group_name, values in data.items():
            _group(self, group_name, source)  # names the unknown group, if it is one
            if not isinstance(values, dict):
                raise SettingsError(f"'{group_name}' must be an object of settings", source)
            for key, value in values.items():
                set_value(self, f"{group_name}.{key}", value, source)

    def save(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps(self.to_dict(), indent=2) + "\n")

    @classmethod
    def load(cls, path: str | Path) -> "Settings":
        path = Path(path)
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise SettingsError("settings file not found", str(path)) from None
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise SettingsError(f"not a readable JSON settings file ({exc.__class__.__name__})", str(path)) from None
        return cls.from_dict(data, str(path))


def without_filters(base: Settings | None = None, keep: tuple[str, ...] = (), **changes) -> Settings:
    """A copy of `base` (default: the defaults) with every filter group (one with `switch_off`:
    AO, bloom, AA, motion blur, ...) switched off but those named in `keep`, then `changes`
    applied (group__key=value): what a reference without those filters renders."""
    s = base.copy() if base is not None else Settings()
    for name in s.group_names():
        group = getattr(s, name)
        if name not in keep and hasattr(group, "switch_off"):
            group.switch_off()
    for key, value in changes.items():
        set_value(s, key.replace("__", "."), value, "settings")
    return s


@dataclass(frozen=True)
class Leaf:
    """One setting: its dotted key, current value, type and metadata."""

    key: str
    value: Any
    type: type
    help: str
    choices: tuple | None
    min: float | None
    max: float | None
    log: bool


def walk(settings: Settings) -> Iterator[Leaf]:
    """Every leaf of the tree in declaration order (the panel is generated from this)."""
    for name in settings.group_names():
        group = getattr(settings, name)
        for f in dataclasses.fields(group):
            m = f.metadata
            value = getattr(group, f.name)
            yield Leaf(f"{name}.{f.name}", value, type(f.default), m["help"], _choices(f), m["min"], m["max"], m["log"])


def get_value(settings: Settings, key: str) -> Any:
    group, name = _split(settings, key, "settings")
    return getattr(group, name)


def set_value(settings: Settings, key: str, value: Any, source: str = "--set") -> None:
    """Set one leaf from a Python value (JSON/panel) after checking type and range."""
    group, name = _split(settings, key, source)
    f = next(f for f in dataclasses.fields(group) if f.name == name)
    setattr(group, name, _validate(key, f, value, source))


def apply_override(settings: Settings, text: str) -> None:
    """Apply one `group.key=value` string, parsing value by the leaf's type."""
    if "=" not in text:
        raise SettingsError(f"expected KEY=VALUE, got '{text}'", "--set")
    key, raw = (part.strip() for part in text.split("=", 1))
    group, name = _split(settings, key, "--set")
    f = next(f for f in dataclasses.fields(group) if f.name == name)
    set_value(settings, key, _parse(key, f, raw), "--set")


# ---- internals ------------------------------------------------------------------------


def _group_to_dict(group) -> dict:
    out = {}
    for f in dataclasses.fields(group):
        v = getattr(group, f.name)
        out[f.name] = list(v) if isinstance(v, tuple) else v
    return out


def _choices(f: dataclasses.Field) -> tuple | None:
    choices = f.metadata["choices"]
    return tuple(choices()) if callable(choices) else choices


def _group(settings: Settings, name: str, source: str):
    names = settings.group_names()
    if name not in names:
        raise SettingsError(f"unknown settings group '{name}' (groups: {', '.join(names)})", source)
    return getattr(settings, name)


def _split(settings: Settings, key: str, source: str):
    if key.count(".") != 1:
        raise SettingsError(f"setting '{key}' must look like group.name, e.g. render.exposure", source)
    group_name, name = key.split(".")
    group = _group(settings, group_name, source)
    names = [f.name for f in dataclasses.fields(group)]
    if name not in names:
        raise SettingsError(f"unknown setting '{key}' (in {group_name}: {', '.join(names)})", source)
    return group, name


def _parse(key: str, f: dataclasses.Field, raw: str):
    kind = type(f.default)
    try:
        if kind is bool:
            low = raw.lower()
            if low in ("1", "true", "on", "yes"):
                return True
            if low in ("0", "false", "off", "no"):
                return False
            raise ValueError
        if kind is int:
            return int(raw)
        if kind is float:
            return float(raw)
        if kind is tuple:
            return tuple(float(x) for x in raw.split(","))
        return raw
    except ValueError:
        raise SettingsError(f"bad value '{raw}' for {key}: expected {_describe(f)}", "--set") from None


def _validate(key: str, f: dataclasses.Field, value: Any, source: str):
    kind = type(f.default)
    m = f.metadata
    bad = SettingsError(f"bad value {value!r} for {key}: expected {_describe(f)}", source)
    if kind is bool:
        if not isinstance(value, bool):
            raise bad
        return value
    if kind in (int, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise bad
        if kind is int and not float(value).is_integer():
            raise bad
        value = kind(value)
        if not math.isfinite(value):
            raise bad
        if (m["min"] is not None and value < m["min"]) or (m["max"] is not None and value > m["max"]):
            raise bad
        return value
    if kind is tuple:
        if not isinstance(value, (list, tuple)) or len(value) != len(f.default):
            raise bad
        try:
            out = tuple(float(x) for x in value)
        except (TypeError, ValueError):
            raise bad from None
        if not all(math.isfinite(x) for x in out):
            raise bad
        return out
    if not isinstance(value, str):
        raise bad
    if m["choices"] and value not in _choices(f):
        raise bad
    if m.get("check") is not None:
        m["check"](value)
    return value


def _describe(f: dataclasses.Field) -> str:
    m = f.metadata
    kind = type(f.default)
    if m["choices"]:
        return "one of " + ", ".join(_choices(f))
    if kind is bool:
        return "true or false"
    if kind in (int, float):
        rng = f" in [{m['min']:g}, {m['max']:g}]" if m["min"] is not None and m["max"] is not None else ""
        return ("an integer" if kind is int else "a number") + rng
    if kind is tuple:
        return f"{len(f.default)} comma-separated numbers"
    return "text"
