"""The frame graph: which passes run for a scene, settings and requested view, and why not.

Each pass declares the descriptors of the targets it creates, what it reads and writes for the
current settings, the names it publishes on the frame's blackboard (e.g. "ao": the AO that
lighting uses, "final": the finished image), its viewable outputs, and when it is disabled (by
the settings) or not needed (by the scene).

Planning has two walks. Forwards, in frame order, each pass that is not disabled publishes its
names, and each read of "@name" is resolved against what the passes before it published (a name
nobody published is no read at all). A pass that the scene does not need publishes only names
that no runnable pass holds yet: a reader then reads what it would read, gets the neutral stand-in
(AO of 1), and the plan can say why the pass did not run; but a link of a chain that is not needed
(say a filter of the finished image) leaves the chain's name to the link before it. Backwards, from the target the requested view ends in, a pass runs
only if something downstream reads what it writes. The result is a value, `Plan`: the ordered
steps, each with its reason when skipped, the targets to allocate and their memory, and the
resolved names. Planning needs no GL.

Compare Filament's FrameGraph (passes declare reads and writes, compile() culls the unreferenced
ones) and its Blackboard (passes find each other's resources by name).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from viewer.render.graph.scene_traits import SceneTraits
from viewer.render.graph.targets import TargetDesc
from viewer.render.graph.views import View

DISABLED = "disabled"
NOT_NEEDED = "not needed"
NOT_CONSUMED = "not consumed"
ALIAS = "@"
OUTPUT = "output"  # the picture at the output size, which the present pass writes when it runs


class Stage:
    """Where a pass's `order` puts it; passes of one stage run in the order of their offsets."""

    GEOMETRY = 100
    AO = 200
    LIGHTING = 300
    TRANSPARENCY = 400
    HDR_EFFECTS = 500  # on linear radiance: motion blur, bloom
    TONEMAP = 600
    LDR_EFFECTS = 700  # on the displayed image: antialiasing, vignettes
    DEBUG = 800
    PRESENT = 900


class Pass:
    """A render pass, declared in data and run by `execute(frame)`.

    Declarations (no GL, so that a plan can be made without a context):
    - `name`, `summary`, `order` (a Stage plus an offset) and `views` (what it offers to show);
    - `targets(settings, traits)`: descriptors of the targets it creates;
    - `io(settings)`: (reads, writes); a read may be "@name", resolved on the blackboard;
      `traits_io(traits, settings)` adds those that follow from the scene;
    - `publish(settings)`: {name: target} it puts on the blackboard when it can run;
    - `disabled(settings)` and `not_needed(traits, settings)`: a short explanation, or None;
    - `terms`, `optional_writes` and `buffer_bytes`, where they apply (see each).
    `execute(frame)` does the GL work; `release()` frees what the pass created."""

    name = "pass"
    summary = ""
    order: float = 0.0
    views: tuple[View, ...] = ()

    def targets(self, settings, traits: SceneTraits) -> dict[str, TargetDesc]:
        return {}

    def io(self, settings) -> tuple[tuple[str, ...], tuple[str, ...]]:
        return (), ()

    def publish(self, settings) -> dict[str, str]:
        return {}

    def traits_io(self, traits: SceneTraits, settings) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """Reads and writes that follow from the scene, added to `io`'s: the G-buffer targets of
        the material features the scene's materials use, say."""
        return (), ()

    def disabled(self, settings) -> str | None:
        return None

    def not_needed(self, traits: SceneTraits, settings) -> str | None:
        return None

    def why_runs(self, traits: SceneTraits, settings) -> str | None:
        """Where a running pass's reason is worth saying (what it is for in this frame, how
        often it really works), one sentence; None: its summary says enough."""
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

    def content_key(self, frame):
        """For a pass whose writes are persistent targets (TargetDesc.persistent): what their
        contents are made from, hashable (e.g. an environment's file and settings). While it is
        the same, the renderer keeps the contents and does not run the pass again. None: the
        pass runs every frame."""
        return None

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
    reads: tuple[str, ...]  # resolved: target names
    writes: tuple[str, ...]
    bytes: int = 0  # its targets' and buffers' memory
    buffer_bytes: int = 0  # the buffers' part (light lists): targets are shared between steps, buffers not
    terms: dict = field(default_factory=dict)  # see Pass.terms
    aliases: dict = field(default_factory=dict)  # the "@name" reads: name -> target (None: unpublished)
    explained: bool = False  # a running pass whose detail says why it runs (Pass.why_runs)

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
    output: str  # the target the frame ends in
    size: tuple[int, int]  # the output size
    steps: list[PlanStep]
    targets: dict[str, TargetDesc] = field(default_factory=dict)
    names: dict[str, str] = field(default_factory=dict)  # the blackboard: published name -> target
    render_size: tuple[int, int] | None = None  # the size the scene is rendered at (None: as `size`)
    traits: SceneTraits | None = None  # what the frame was planned for

    def __post_init__(self):
        self.render_size = self.render_size or self.size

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
        return (sum(d.bytes_at(self.render_size, self.size) for d in self.targets.values())
                + sum(s.buffer_bytes for s in self.running))

    def step(self, name: str) -> PlanStep:
        return next(s for s in self.steps if s.name == name)

    def resolve(self, name: str) -> str | None:
        """The target a published name stands for in this frame (None: nothing published it)."""
        return self.names.get(name.removeprefix(ALIAS))

    def produced(self, name: str) -> str | None:
        """The target a published name stands for, if a running pass writes it this frame."""
        target = self.resolve(name)
        return target if target in self.targets else None

    def to_dict(self) -> dict:
        return {"view": self.view, "output": self.output, "size": list(self.size),
                "passes": [s.to_dict() for s in self.steps], "total_bytes": self.total_bytes}


def collect_targets(passes: list[Pass], settings, traits: SceneTraits) -> dict[str, TargetDesc]:
    """Every pass's target descriptors; two passes that create one target must agree on it."""
    out: dict[str, TargetDesc] = {}
    for p in passes:
        for name, desc in p.targets(settings, traits).items():
            if out.setdefault(name, desc) != desc:
                raise ValueError(f"passes disagree on target '{name}': {out[name]} and {desc} ({p.name})")
    return out


def _resolve(names, board: dict[str, str]) -> tuple[str, ...]:
    out = []
    for n in names:
        target = board.get(n[1:]) if n.startswith(ALIAS) else n
        if target is not None and target not in out:
            out.append(target)
    return tuple(out)


def plan_frame(passes: list[Pass], traits: SceneTraits, settings, view: View, size: tuple[int, int],
               render_size: tuple[int, int] | None = None) -> Plan:
    """Walk the passes forwards (names) and back from the view's target; see the module docstring."""
    prune = settings.plan.prune
    render_size = render_size or size
    held: dict[str, tuple[str, bool]] = {}  # name -> (target, whether its publisher can run)
    board: dict[str, str] = {}  # name -> target
    decisions = []
    for p in passes:  # forwards: who can run, what each read names
        raw_reads, writes = p.io(settings)
        more_reads, more_writes = p.traits_io(traits, settings)
        raw_reads, writes = tuple(raw_reads) + tuple(more_reads), tuple(writes) + tuple(more_writes)
        if f"{ALIAS}view" in raw_reads:
            board["view"] = _resolve((view.output,), board)[0]
        off = p.disabled(settings)
        unneeded = p.not_needed(traits, settings) if (prune and not off) else None
        aliases = {n[1:]: board.get(n[1:]) for n in raw_reads if n.startswith(ALIAS)}
        decisions.append((p, _resolve(raw_reads, board), tuple(writes), off, unneeded, aliases))
        if not off:
            for name, target in p.publish(settings).items():
                if not unneeded or name not in held or not held[name][1]:
                    held[name] = (target, not unneeded)
                    board[name] = target
    view_target = _resolve((view.output,), board)
    present = held.get(OUTPUT)
    output = present[0] if present and present[1] else (view_target[0] if view_target else view.output)
    needed = {output, OUTPUT}  # the present pass is asked for even where it need not run, to say why
    decided: dict[str, PlanStep] = {}
    for p, reads, writes, off, unneeded, aliases in reversed(decisions):  # backwards: who is consumed
        consumed = bool(set(writes) & needed) or (not prune and bool(writes))
        if off:
            step = PlanStep(p.name, False, DISABLED, off, reads, writes)
        elif not consumed:
            readers = [(q.name, decided[q.name]) for q, q_reads, *_ in decisions
                       if q.name in decided and set(q_reads) & set(writes)]
            step = PlanStep(p.name, False, NOT_CONSUMED, _unconsumed_detail(writes, output, readers), reads, writes)
        elif unneeded:
            step = PlanStep(p.name, False, NOT_NEEDED, unneeded, reads, writes)
        else:
            terms = {t: (None if (why and why[0] == NOT_NEEDED and not prune) else why)
                     for t, why in p.terms(traits, settings).items()}
            why = p.why_runs(traits, settings)
            step = PlanStep(p.name, True, None, why or p.summary, reads, writes, terms=terms, explained=why is not None)
            needed |= set(reads)
        step.aliases = aliases
        decided[p.name] = step
    steps = [decided[p.name] for p in passes]
    read = {output} | {t for s in steps if s.runs for t in s.reads}
    for p, s in zip(passes, steps):
        dropped = set(p.optional_writes(settings)) - read
        if dropped:
            s.writes = tuple(t for t in s.writes if t not in dropped)
    descriptors = collect_targets(passes, settings, traits)
    produced = {t for s in steps if s.runs for t in s.writes}
    targets = {t: descriptors[t] for s in steps if s.runs for t in s.reads + s.writes if t in produced and t in descriptors}
    for p, s in zip(passes, steps):
        if s.runs:
            s.buffer_bytes = int(p.buffer_bytes(settings, render_size, set(s.writes)))
            s.bytes = int(sum(descriptors[t].bytes_at(render_size, size) for t in s.writes if t in descriptors)) + s.buffer_bytes
    return Plan(view.name, output, size, steps, targets, dict(board), render_size, traits)


def _unconsumed_detail(writes, output: str, readers=()) -> str:
    """Why nothing reads a pass's targets; `readers`: the later (name, PlanStep) that would, which
    do not run themselves: naming them and their reason says where the chain stops."""
    if not writes:
        return "it has no work for this view"
    detail = f"nothing on the way to '{output}' reads {', '.join(writes)}"
    if readers:
        detail += "; " + "; ".join(f"{name} would, but is {step.reason}" for name, step in readers)
    return detail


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
        if s.explained:
            lines.append(f"  {s.name}: runs: {s.detail}")
        if s.terms:
            parts = [t if why is None else f"no {t} ({why[0]}: {why[1]})" for t, why in s.terms.items()]
            lines.append(f"  {s.name} terms: {'; '.join(parts)}")
    for s in plan.skipped:
        lines.append(f"  {s.name}: {s.reason}: {s.detail}")
    size = f"{plan.size[0]}x{plan.size[1]}"
    if plan.render_size != plan.size:
        size += f" (rendered at {plan.render_size[0]}x{plan.render_size[1]})"
    lines.append(f"targets: {', '.join(plan.targets)}  total {plan.total_bytes / 2**20:.2f} MiB at {size}")
    return "\n".join(lines)
