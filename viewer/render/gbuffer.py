"""The G-buffer layout, defined once.

The geometry pass, every pass that reads the G-buffer, the debug views and the memory report
all read this table. Shader output locations and sampler names are generated from it
(`glsl_outputs`, `glsl_samplers`), so no attachment index is written by hand anywhere.

Formats, and why (see `viewer bench precision` for the study behind the defaults):
- albedo: RGBA8 holding sRGB-encoded base colour, so that 8 bits are spent where the eye sees
  them, and the material's occlusion in alpha.
- normal: octahedral RG16 unorm, 4 bytes for a unit vector with about 0.005 degrees of error.
- material: RG16 unorm, metallic and roughness. 8 bits of roughness move a sharp highlight by
  up to 4/255 against the forward reference; 16 bits keep it within 1/255.
- emissive: RGBA16F, HDR emitted radiance.
- vdepth: R32F positive linear view depth (0 marks the background). Positions are rebuilt from it,
  which keeps full float precision at any near/far ratio.
- depth: the hardware depth buffer, for depth testing only: 32-bit float with reversed Z by
  default (near maps to 1, far to 0, clip control [0, 1]), whose relative precision is about the
  same at every distance; 24-bit standard Z loses surfaces that are close together far away when
  near is small (gbuffer.depth).
- position: optional RGBA32F camera-relative position, for the precision study only.

The material extensions' targets exist only in a frame whose drawn materials use the feature
(the plan's traits name them; a scene without them keeps the 28 bytes above). GL gives a
framebuffer at most 8 colour attachments (llvmpipe's GL_MAX_DRAW_BUFFERS), and the core with
velocity takes 6, so the extensions get two:
- specular (KHR_materials_specular, _ior, spec-gloss): RGBA8, the dielectric's F0 square-rooted
  (8 bits then step by 1.6 % of F0 at the usual 0.04, not 10 %) and F90 over the alpha's codes
  0-254; its top code 255 marks specular-glossiness (F90 = 1, the diffuse weighted by 1 - F per
  channel where KHR_materials_specular takes 1 - max(F)), so no target is needed for it; 4 B/px.
- layers (clearcoat, sheen, iridescence, anisotropy, any of them): RGBA32UI, 128 bits packed by
  hand (shaders/common/gbuffer_features.glsl): coat factor, coat roughness (square-rooted: a
  mirror's 0.05 then steps by 0.07 %, not 8 %, which moved its highlight by 3/255), sheen roughness
  and anisotropy strength at 8 bits; the coat's own octahedral normal at the base normal's 16 bits a
  component (a coat is a sharp mirror: 11 bits moved its highlight by 3/255); the sheen colour
  square-rooted at 8 bits a channel (as even as sRGB there, and decoded by a multiply where sRGB
  costs the lighting pass three pow()) and the iridescence factor at 8; the film thickness at 12 bits
  over 0-2000 nm (0.5 nm), its ior over 1-3 at 10 (the film's colours follow its optical path: 8
  bits moved them by 5/255), and the anisotropy direction as one angle, 10 bits over half a turn
  (0.18 degrees), in a basis made from the stored normal (the lobe is the same both ways); 16 B/px.
  Each feature's fields are written and read only where the scene compiles it in.
- diffuse transmission (KHR_materials_diffuse_transmission) rides in the specular target: there
  is no ninth attachment. Where a drawn material has it, that target is RGBA16 unorm instead,
  each channel two 8-bit codes: the specular's as before in the high byte (the same values), the
  translucency's colour (square-rooted) and factor in the low byte; 8 B/px.
An unlit surface needs no target: the emissive target's alpha, 1 elsewhere, is 0 there.

The feature mask: where the drawn materials mix features and none, the depth target carries 8
stencil bits (DEPTH32F_STENCIL8, stored in 8 bytes; DEPTH24_STENCIL8 in 4), and the G-buffer pass
writes 1 where the visible surface's material has a lighting feature, 0 elsewhere. The lighting
passes then draw twice, stencil-tested: the core program on 0, the feature program on 1, so that a
pixel pays only for what its material has (on llvmpipe only an early depth or stencil test saves
shading; a branch does not). A classification pass that wrote a mask from the G-buffer cost 15 ms of
the 25 it saved; the stencil comes with the G-buffer's own depth test.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from viewer.render.gpu.gl_raw import GL_DEPTH_COMPONENT32F
from viewer.render.graph.targets import TargetDesc


@dataclass(frozen=True)
class GBufferTarget:
    name: str
    desc: TargetDesc
    glsl_type: str
    channels: str
    optional_setting: str | None = None  # settings key that switches an optional target on
    on_demand: bool = False  # written only where the frame plan keeps it alive (Pass.optional_writes)
    feature: str | None = None  # a material feature's target: in frames whose materials use it


GBUFFER: tuple[GBufferTarget, ...] = (
    GBufferTarget("albedo", TargetDesc(4, "f1"), "vec4", "rgb: base colour (sRGB-encoded), a: occlusion"),
    GBufferTarget("normal", TargetDesc(2, "nu2"), "vec2", "rg: octahedral world-space shading normal"),
    GBufferTarget("material", TargetDesc(2, "nu2"), "vec2", "r: metallic, g: roughness"),
    GBufferTarget("emissive", TargetDesc(4, "f2"), "vec4", "rgb: emitted radiance (linear HDR)"),
    GBufferTarget("vdepth", TargetDesc(1, "f4"), "float", "r: linear view depth in world units, 0 = background"),
    GBufferTarget("velocity", TargetDesc(2, "f2"), "vec2", "rg: screen motion since the last frame, pixels",
                  on_demand=True),
    GBufferTarget("position", TargetDesc(4, "f4"), "vec4", "xyz: camera-relative world position", "gbuffer.position_target"),
    GBufferTarget("specular", TargetDesc(4, "f1"), "vec4", "rgb: sqrt of the dielectric F0, a: its F90 (255: spec-gloss)", feature="specular"),
    GBufferTarget("layers", TargetDesc(4, "u4"), "uvec4", "clearcoat, sheen, iridescence, anisotropy, bit-packed",
                  feature="layers"),
)
# Which material features (Material.features()) need which target; spec-gloss needs the dielectric's
# F0 as specular does; unlit none (the emissive target's alpha).
FEATURE_TARGETS = {"specular": "specular", "spec_gloss": "specular", "clearcoat": "layers", "sheen": "layers",
                   "iridescence": "layers", "anisotropy": "layers", "diffuse_transmission": "specular"}
WIDE_SPECULAR = TargetDesc(4, "nu2")  # the specular target where diffuse transmission shares it
# Lighting shader defines (MAT_*) per feature.
FEATURE_DEFINES = {"specular": "MAT_SPECULAR", "spec_gloss": "MAT_SPECULAR", "clearcoat": "MAT_CLEARCOAT",
                   "sheen": "MAT_SHEEN", "iridescence": "MAT_IRIDESCENCE", "anisotropy": "MAT_ANISOTROPY",
                   "unlit": "MAT_UNLIT", "diffuse_transmission": "MAT_DIFFUSE_TRANSMISSION"}


def target_desc(t: "GBufferTarget", features=frozenset()) -> TargetDesc:
    """A target's format for a frame whose drawn materials have `features`."""
    if t.name == "specular" and "diffuse_transmission" in features:
        return WIDE_SPECULAR
    return t.desc


def feature_targets(features) -> tuple[str, ...]:
    """The G-buffer targets a set of material features needs, in table order."""
    wanted = {FEATURE_TARGETS[f] for f in features if f in FEATURE_TARGETS}
    return tuple(t.name for t in GBUFFER if t.name in wanted)


# Features of surfaces drawn forward, after the opaque frame, which the G-buffer never holds.
FORWARD_FEATURES = frozenset({"transmission", "volume"})


def describe_features(features) -> str | None:
    """For `viewer plan`: the drawn materials' features and the target each extra one needs."""
    features = frozenset(features) - FORWARD_FEATURES
    if not features:
        return None
    parts = []
    for t in GBUFFER:
        users = sorted(f for f in features if FEATURE_TARGETS.get(f) == t.name)
        if users:
            desc = target_desc(t, features)
            parts.append(f"{t.name} ({desc.format_name}, {desc.bytes_per_pixel} B/px) for {', '.join(users)}")
    rest = sorted(f for f in features if f not in FEATURE_TARGETS)
    text = "the drawn materials use " + ", ".join(sorted(features))
    text += ("; extra targets: " + "; ".join(parts)) if parts else "; no extra target"
    return text + (f" ({', '.join(rest)}: no target of its own)" if rest else "")


def feature_defines(features) -> dict:
    return {FEATURE_DEFINES[f]: 1 for f in sorted(features) if f in FEATURE_DEFINES}
DEPTH = GBufferTarget("depth", TargetDesc(1, "f4", depth=True), "float", "hardware depth, for depth testing only")
DEPTH_FORMATS = {  # gbuffer.depth -> the depth target (both 4 bytes per pixel)
    "reversed": TargetDesc(1, "f4", depth=True, internal_format=GL_DEPTH_COMPONENT32F),
    "standard": DEPTH.desc,
}


def depth_desc(settings, traits=None) -> TargetDesc:
    desc = DEPTH_FORMATS[settings.gbuffer.depth]
    return replace(desc, stencil=True) if splits_by_feature(settings, traits) else desc


def lighting_features(material_features) -> frozenset:
    """The features that change the lighting programs (all but none: each has a MAT_* define)."""
    return frozenset(f for f in material_features if f in FEATURE_DEFINES)


def splits_by_feature(settings, traits) -> bool:
    """Whether lighting runs in two stencil-split programs (see the module docstring): deferred,
    the drawn materials have lighting features and some drawn material has none. Where every
    drawn material has one, a split would only cost a second draw."""
    return (traits is not None and settings.materials.feature_mask and settings.lighting.technique != "forward"
            and bool(lighting_features(traits.material_features)) and traits.featureless_materials)

BY_NAME = {t.name: t for t in GBUFFER + (DEPTH,)}


def active_targets(settings, live: set | None = None) -> list[GBufferTarget]:
    """The colour targets the geometry pass writes, in location order. Optional targets are
    written where their setting is on, or (velocity) on demand where the frame plan keeps them
    alive; `live` is the plan's set of live targets (None: every on-demand target). A material
    feature's target is written only where `live` has it (the plan keeps it for the scene's
    features)."""
    from viewer.render.settings import get_value

    out = []
    for t in GBUFFER:
        if t.feature is not None:
            if live is not None and t.name in live:
                out.append(t)
        elif t.on_demand:
            if live is None or t.name in live:
                out.append(t)
        elif t.optional_setting is None or get_value(settings, t.optional_setting):
            out.append(t)
    return out


def bytes_per_pixel(settings, live: set | None = frozenset(), traits=None) -> int:
    features = traits.material_features if traits is not None else frozenset()
    return (sum(target_desc(t, features).bytes_per_pixel for t in active_targets(settings, live))
            + depth_desc(settings, traits).bytes_per_pixel)


def glsl_outputs(settings, live: set | None = None) -> str:
    """`layout(location = N) out ...` for each active target, plus GB_HAS_<NAME> defines."""
    lines = ["// Generated from viewer/render/gbuffer.py: do not edit."]
    for location, t in enumerate(active_targets(settings, live)):
        lines.append(f"#define GB_HAS_{t.name.upper()} 1")
        lines.append(f"layout(location = {location}) out {t.glsl_type} gb_{t.name};")
    return "\n".join(lines) + "\n"


def glsl_samplers() -> str:
    """`uniform sampler2D gb_<name>_tex;` for every colour target (readers bind what they use)."""
    lines = ["// Generated from viewer/render/gbuffer.py: do not edit."]
    lines += [f"uniform {'usampler2D' if t.glsl_type.startswith('u') else 'sampler2D'} gb_{t.name}_tex;  // {t.channels}"
              for t in GBUFFER]
    return "\n".join(lines) + "\n"


def layout_table(settings, size: tuple[int, int], live: set | None = frozenset(), traits=None) -> list[dict]:
    """Rows for the memory report: name, format, bytes per pixel, bytes at `size` (the depth
    target's stencil follows the scene's `traits`)."""
    rows = []
    for t in active_targets(settings, live) + [DEPTH]:
        desc = depth_desc(settings, traits) if t is DEPTH else target_desc(t, traits.material_features if traits else ())
        rows.append({
            "target": t.name,
            "format": desc.format_name,
            "bytes_per_pixel": desc.bytes_per_pixel,
            "bytes": desc.bytes_at(size),
            "channels": t.channels,
        })
    return rows
