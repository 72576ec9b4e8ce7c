"""What the deferred point-and-spot techniques (light volumes, tiled shading) share: they add
to the lit image from the G-buffer, run only when they are the chosen technique and punctual
lighting is on, and have nothing to do in a scene without point or spot lights."""

from __future__ import annotations

from viewer.render import gbuffer
from viewer.render.graph.framegraph import Pass

GBUFFER_READS = ("albedo", "normal", "material", "vdepth")


class PunctualLightingPass(Pass):
    technique = ""  # the lighting.technique that selects this pass
    own_reads: tuple[str, ...] = ()  # what it reads besides the G-buffer and the lit image

    def io(self, settings):
        ao = ("@ao",) if settings.ssao.direct else ()
        return GBUFFER_READS + self.own_reads + ("hdr",) + ao, ("hdr",)

    def disabled(self, settings):
        t = settings.lighting.technique
        if t != self.technique:
            return f"lighting.technique = {t}"
        return None if settings.lighting.punctual else "lighting.punctual = false"

    def traits_io(self, traits, settings):
        stencil = ("depth",) if gbuffer.splits_by_feature(settings, traits) else ()  # the feature mask
        return gbuffer.feature_targets(traits.material_features) + stencil, ()

    def why_runs(self, traits, settings):
        return ("in two programs, split by the G-buffer's stencil bit (materials.feature_mask)"
                if gbuffer.splits_by_feature(settings, traits) else None)

    def not_needed(self, traits, settings):
        return "the scene has no point or spot lights" if traits.punctual_lights == 0 else None
