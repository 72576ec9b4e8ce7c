"""The frame graph: which passes run for a scene, settings and requested output, and why not.

Each pass declares the targets it reads and writes for the current settings and says when it
is disabled (by the settings) or not needed (by the scene). Planning starts from the target
the requested view shows and walks the passes backwards: a pass runs only if something
downstream reads what it writes. The result is a value, `Plan`: the ordered steps, each with
its reason when skipped, the targets to allocate and their memory. Planning needs no GL.

Compare Filament's FrameGraph (passes declare reads and writes, compile() culls the
unreferenced ones), in a couple of hundred lines of Python.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from viewer.render.targets import TargetDesc

DISABLED = "disabled"
NOT_NEEDED = "not needed"
NOT_CONSUMED = "not consumed"


@dataclass(frozen=True)
class SceneTraits:
    """What a scene calls for, computed once per scene (and per time for animated lights)."""

    point_lights: int = 0
    spot_lights: int = 0
    directional_lights: int = 0
    emissive: bool = False
    blended: bool = False
    triangles: int = 0
    # For the bloom bound (viewer/render/brightness.py): max-channel light and material extremes.
    directional_irradiance: float = 0.0  # sum over directional lights of colour * intensity
    ambient_radiance: float = 0.0
    albedo_max: float = 0.0
    roughness_min: float = 1.0
    animated: bool = False  # meshes move (animated nodes); moving lights alone do not count
    camera_moving: bool = False  # the camera moved since the previous frame (or a shutter was given)
    inputs: frozenset = frozenset()  # names of arrays handed to render(..., inputs=...)

    @property
    def moving(self) -> bool:
        """Whether anything moves on screen: animated meshes, or the camera."""
        return self.animated or self.camera_moving

    @classmethod
    def of(cls, scene, inputs=(), camera_moving: bool = False) -> "SceneTraits":
        mats = _material_traits(scene)
        rig = scene.light_rig
        rig_spots = int(rig.is_spot.sum()) if rig is not None else 0
        rig_points = len(rig) - rig_spots if rig is not None else 0
        return cls(
            point_lights=rig_points + sum(1 for l in scene.lights if l.type == "point" and l.intensity > 0),
            spot_lights=rig_spots + sum(1 for l in scene.lights if l.type == "spot" and l.intensity > 0),
            directional_lights=sum(1 for l in scene.lights if l.type == "directional" and l.intensity > 0),
            directional_irradiance=sum(max(l.color) * l.intensity for l in scene.lights if l.type == "directional" and l.intensity > 0),
            ambient_radiance=float(max(scene.ambient_color)) * float(scene.ambient_intensity),
            triangles=scene.triangle_count,
            animated=scene.geometry_animated,
            camera_moving=bool(camera_moving),
            inputs=frozenset(inputs),
            **mats,
        )

    @property
    def punctual_lights(self) -> int:
        return self.point_lights + self.spot_lights


def _material_traits(scene) -> dict:
    """The material part of the traits, computed once per scene (it scans textures)."""
    key = (len(scene.materials), len(scene.meshes), len(scene.instances))
    cached = scene.__dict__.get("_material_traits")
    if cached is None or cached[0] != key:
        from viewer.render.brightness import material_bounds

        used = [scene.materials[m] for m in {scene.meshes[i.mesh].material for i in scene.instances}]
        albedo, rough = material_bounds(scene)
        cached = scene.__dict__["_material_traits"] = (key, {
            "emissive": any(m.is_emissive for m in used), "blended": any(m.alpha_mode == "BLEND" for m in used),
            "albedo_max": albedo, "roughness_min": rough})
    return cached[1]


class Pass:
    """A render pass: a name, reads and writes, the rules for when it runs, and `execute`.

    Subclasses override `io`, and where it applies `disabled` and `not_needed`, which return
    a short explanation or None. `execute(frame)` does the GL work; `release()` frees what
    the pass created. Declarations need no GL, so a plan can be made without a context."""

    name = "pass"
    summary = ""

    def io(self, settings) -> tuple[tuple[str, ...], tuple[str, ...]]:
        return (), ()

    def disabled(self, settings) -> str | None:
        return None

    def not_needed(self, traits: SceneTraits, settings) -> str | None:
        return None

    def terms(self, traits: SceneTraits, settings) -> dict[str, tuple[str, str] | None]:
        """The optional parts of a running pass (shader terms, e.g. the screen pass's directional
        light): each maps to None when it is computed, else to (DISABLED or NOT_NEEDED, why)."""
        return {}

    def optional_writes(self, settings) -> tuple[str, ...]:
        """Outputs the pass makes only when a running pass reads them (e.g. the G-buffer's
        velocity, for motion blur). The plan drops the others, and `frame.live` says which stay."""
        return ()

    def buffer_bytes(self, settings, size, writes: set) -> int:
        """Memory of GPU buffers (not targets) the pass fills for these outputs, e.g. light lists."""
        return 0

    def execute(self, frame) -> None:
        raise NotImplementedError

    def release(self) -> None:
        pass


@dataclass
class PlanStep:
    name: str
    runs: bool
    reason: str | None  # None when it runs, else DISABLED / NOT_NEEDED / NOT_CONSUMED
    detail: str  # a sentence saying why, for people
    reads: tuple[str, ...]
    writes: tuple[str, ...]
    bytes: int = 0  # its targets' and buffers' memory
    buffer_bytes: int = 0  # the buffers' part (light lists): targets are shared between steps, buffers not
    terms: dict = field(default_factory=dict)  # see Pass.terms

    @property
    def terms_on(self) -> tuple[str, ...]:
        return tuple(t for t, why in self.terms.items() if why is None)

    def to_dict(self) -> dict:
        return {"name": self.name, "runs": self.runs, "reason": self.reason, "detail": self.detail,
                "reads": list(self.reads), "writes": list(self.writes), "bytes": self.bytes,
                "terms": {t: (None if why is None else f"{why[0]}: {why[1]}") for t, why in self.terms.items()}}


@dataclass
class Plan:
    view: str
    output: str  # the target the view shows
    size: tuple[int, int]
    steps: list[PlanStep]
    targets: dict[str, TargetDesc] = field(default_factory=dict)

    @property
    def running(self) -> list[PlanStep]:
        return [s for s in self.steps if s.runs]

    @property
    def skipped(self) -> list[PlanStep]:
        return [s for s in self.steps if not s.runs]

    @property
    def live(self) -> set[str]:
        """Every target and resource a running pass writes."""
        return {t for s in self.steps if s.runs for t in s.writes}

    @property
    def total_bytes(self) -> int:
        """Targets, each counted once, plus the buffers running passes fill."""
        return sum(d.bytes_at(self.size) for d in self.targets.values()) + sum(s.buffer_bytes for s in self.running)

    def step(self, name: str) -> PlanStep:
        return next(s for s in self.steps if s.name == name)

    def to_dict(self) -> dict:
        return {"view": self.view, "output": self.output, "size": list(self.size),
                "passes": [s.to_dict() for s in self.steps], "total_bytes": self.total_bytes}


def plan_frame(passes: list[Pass], traits: SceneTraits, settings, output: str, size: tuple[int, int],
               descriptors: dict[str, TargetDesc]) -> Plan:
    """Walk the passes back from `output`; see the module docstring."""
    prune = settings.plan.prune
    needed = {output}
    decided: dict[str, PlanStep] = {}
    for p in reversed(passes):
        reads, writes = p.io(settings)
        off = p.disabled(settings)
        consumed = bool(set(writes) & needed) or (not prune and bool(writes))
        unneeded = p.not_needed(traits, settings) if prune else None
        if off:
            step = PlanStep(p.name, False, DISABLED, off, reads, writes)
        elif not consumed:
            step = PlanStep(p.name, False, NOT_CONSUMED, _unconsumed_detail(writes, output), reads, writes)
        elif unneeded:
            step = PlanStep(p.name, False, NOT_NEEDED, unneeded, reads, writes)
        else:
            terms = {t: (None if (why and why[0] == NOT_NEEDED and not prune) else why)
                     for t, why in p.terms(traits, settings).items()}
            step = PlanStep(p.name, True, None, p.summary, reads, writes, terms=terms)
            needed |= set(reads)
        decided[p.name] = step
    steps = [decided[p.name] for p in passes]
    read = {output} | {t for s in steps if s.runs for t in s.reads}
    for p, s in zip(passes, steps):
        dropped = set(p.optional_writes(settings)) - read
        if dropped:
            s.writes = tuple(t for t in s.writes if t not in dropped)
    produced = {t for s in steps if s.runs for t in s.writes}
    targets = {t: descriptors[t] for s in steps if s.runs for t in s.reads + s.writes if t in produced and t in descriptors}
    for p, s in zip(passes, steps):
        if s.runs:
            s.buffer_bytes = int(p.buffer_bytes(settings, size, set(s.writes)))
            s.bytes = int(sum(descriptors[t].bytes_at(size) for t in s.writes if t in descriptors)) + s.buffer_bytes
    return Plan(settings.render.view, output, size, steps, targets)


def _unconsumed_detail(writes, output: str) -> str:
    if not writes:
        return "it has no work for this view"
    return f"nothing on the way to '{output}' reads {', '.join(writes)}"


def format_plan(plan: Plan) -> str:
    """A table for `viewer plan` and `--stats`."""
    rows = [("pass", "runs", "reason", "reads", "writes", "MiB")]
    for s in plan.steps:
        rows.append((s.name, "yes" if s.runs else "no", s.reason or "", ",".join(s.reads), ",".join(s.writes),
                     f"{s.bytes / 2**20:.2f}" if s.runs else ""))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    for s in plan.running:
        if s.terms:
            parts = [t if why is None else f"no {t} ({why[0]}: {why[1]})" for t, why in s.terms.items()]
            lines.append(f"  {s.name} terms: {'; '.join(parts)}")
    for s in plan.skipped:
        lines.append(f"  {s.name}: {s.reason}: {s.detail}")
    lines.append(f"targets: {', '.join(plan.targets)}  total {plan.total_bytes / 2**20:.2f} MiB at {plan.size[0]}x{plan.size[1]}")
    return "\n".join(lines)
