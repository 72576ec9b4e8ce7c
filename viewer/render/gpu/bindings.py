"""Textures onto the samplers a program declares, each on a unit of its own, numbered here.

Programs name what they sample: `gb_<target>_tex` for the G-buffer (generated from
viewer/render/gbuffer.py), `u_<name>` for everything else. A binder gives each sampler the next
free unit, sets bilinear filtering for the draw where the shader asks for it, and puts filters
back to nearest afterwards (pool targets are nearest unless a draw says otherwise)."""

from __future__ import annotations

from dataclasses import dataclass

import moderngl

from viewer.render import gbuffer
from viewer.render.gpu.gpu_scene import MATERIAL_UNITS, declares


@dataclass(frozen=True)
class Sampled:
    """An input of a draw: a target name (or a texture), bilinear or not, and the 1x1 stand-in
    ("black" or "white") used where no running pass produced the target."""

    source: object  # str (target name) or moderngl.Texture; None: the stand-in
    linear: bool = False
    fallback: str = "black"
    sampler: object = None  # a moderngl.Sampler whose filtering replaces the texture's for this draw


def linear(source, fallback: str = "black") -> Sampled:
    return Sampled(source, True, fallback)


class SamplerBinder:
    def __init__(self, frame, program, first_unit: int = 0):
        self.frame = frame
        self.program = program
        self.unit = first_unit
        self._filtered: list[moderngl.Texture] = []
        self._samplers: list[tuple[object, int]] = []

    def bind(self, sampler: str, source) -> None:
        """Bind a target name, a texture or a Sampled to `sampler`, if the program declares it."""
        if not declares(self.program, sampler):
            return
        spec = source if isinstance(source, Sampled) else Sampled(source)
        tex = spec.source
        if tex is None or isinstance(tex, str):
            tex = self.frame.target_or(tex, spec.fallback)
        if spec.linear:
            tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
            self._filtered.append(tex)
        tex.use(self.unit)
        if spec.sampler is not None:
            spec.sampler.use(self.unit)
            self._samplers.append((spec.sampler, self.unit))
        self.program[sampler].value = self.unit
        self.unit += 1

    def bind_all(self, inputs: dict) -> "SamplerBinder":
        for sampler, source in inputs.items():
            self.bind(sampler, source)
        return self

    def gbuffer(self) -> "SamplerBinder":
        """Every G-buffer target the program samples (`gb_<name>_tex`)."""
        for t in gbuffer.GBUFFER:
            self.bind(f"gb_{t.name}_tex", t.name)
        return self

    def restore(self) -> None:
        for tex in self._filtered:
            tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
        self._filtered.clear()
        for sampler, unit in self._samplers:
            sampler.clear(unit)
        self._samplers.clear()


def mesh_binder(frame, program) -> SamplerBinder:
    """A binder for programs that also sample material textures (their units come first: gpu_scene.MATERIAL_UNITS)."""
    return SamplerBinder(frame, program, first_unit=len(MATERIAL_UNITS))
