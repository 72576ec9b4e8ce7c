"""What every benchmark shares: a renderer session, fenced medians, Markdown tables, JSON, plots."""

from __future__ import annotations

import json
import sys
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np


def progress(message: str) -> None:
    """Benchmarks report progress on stderr; stdout carries only their tables."""
    print(message, file=sys.stderr, flush=True)


@contextmanager
def renderer_session(size):
    from viewer.render.gpu.context import create_headless_context, release_context
    from viewer.render.renderer import Renderer

    ctx = create_headless_context()
    renderer = Renderer(ctx, size, timing="fence")
    try:
        yield renderer
    finally:
        renderer.release()
        release_context(ctx)


def timed_frames(renderer, scene, camera, settings, frames: int, warmup: int = 1, **kw) -> list:
    """`frames` renders after `warmup` untimed ones (the first pays for shader compilation and
    uploads); kw goes to Renderer.render: time, inputs, aspect, shutter..."""
    out = [renderer.render(scene, camera, settings, **kw) for _ in range(warmup + frames)]
    return out[warmup:]


def summed_ms(frame, passes=None) -> float:
    """One frame's ms of `passes` together (all passes if None)."""
    return sum(frame.timings.get(p, 0.0) for p in passes) if passes else frame.total_ms


def median_of(frames: list, passes=None) -> float:
    """Median over frames of the summed ms of `passes` (all passes if None)."""
    return float(np.median([summed_ms(f, passes) for f in frames]))


class Session:
    """Renderers per size on one context, made when first asked for and released together."""

    default_size: tuple[int, int] | None = None

    def __init__(self, ctx, timing: str = "auto"):
        self.ctx = ctx
        self.timing = timing
        self._renderers = {}

    def renderer(self, size):
        from viewer.render.renderer import Renderer

        if size not in self._renderers:
            self._renderers[size] = Renderer(self.ctx, size, timing=self.timing)
        return self._renderers[size]

    def render(self, scene, camera, settings, size=None, **kw):
        return self.renderer(size or self.default_size).render(scene, camera, settings, **kw)

    def release(self) -> None:
        for r in self._renderers.values():
            r.release()
        self._renderers.clear()


def median_ms(renderer, scene, camera, settings, passes, frames: int, warmup: int = 1, **kw) -> tuple[float, object]:
    """Median over `frames` of the summed fenced ms of `passes` (all passes if None), and the
    last frame."""
    timed = timed_frames(renderer, scene, camera, settings, frames, warmup, **kw)
    return median_of(timed, passes), timed[-1]


def markdown_table(rows: list[dict], columns: list[tuple[str, str, str]]) -> str:
    """columns: (key, header, format)."""
    head = "| " + " | ".join(h for _, h, _ in columns) + " |"
    rule = "|" + "|".join("---" for _ in columns) + "|"
    def cell(v, f):
        if isinstance(v, float) and not np.isfinite(v):
            return "-"
        text = format(v, f) if f and isinstance(v, (int, float)) and not isinstance(v, bool) else str(v)
        return text.replace("|", "\\|")  # a pipe inside a cell would split it

    body = ["| " + " | ".join(cell(r[k], f) for k, _, f in columns) + " |" for r in rows]
    return "\n".join([head, rule] + body)


def _finite(v):
    if isinstance(v, float) and not np.isfinite(v):
        return None  # JSON has no NaN
    if isinstance(v, dict):
        return {k: _finite(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_finite(x) for x in v]
    return v


class Rows(list):
    """A bench's result rows. Each row is also kept in FINISHED when it is added (append, +=,
    extend), and announced on stderr: a long bench shows its progress, and on Ctrl-C the command
    still writes what it measured (`interrupted`)."""

    def append(self, row) -> None:
        super().append(row)
        _finished(row)

    def extend(self, rows) -> None:
        rows = list(rows)
        super().extend(rows)
        for row in rows:
            _finished(row)

    def __iadd__(self, rows):
        self.extend(rows)
        return self


FINISHED: list[dict] = []  # every row of the running bench command, in the order it was finished
_finished_ids: set[int] = set()
_started = [time.perf_counter()]


def start_rows() -> None:
    """A bench command begins: no rows yet."""
    FINISHED.clear()
    _finished_ids.clear()
    _started[0] = time.perf_counter()


def _finished(row: dict) -> None:
    if id(row) in _finished_ids:  # an inner list's row, added again to the outer list
        return
    _finished_ids.add(id(row))
    FINISHED.append(row)
    label = " ".join(str(v) for k, v in row.items() if isinstance(v, str) and v and k != "note")[:90]
    progress(f"  row {len(FINISHED)} done ({time.perf_counter() - _started[0]:.0f} s){': ' + label if label else ''}")


def interrupted(args) -> int:
    """Ctrl-C during a bench: the rows finished so far as a table on stdout and in --json (marked
    "interrupted": true), then exit code 130."""
    rows = list(FINISHED)
    if rows:
        keys = list(dict.fromkeys(k for r in rows for k, v in r.items() if isinstance(v, (str, int, float, bool))))
        print(markdown_table([{k: r.get(k, "") for k in keys} for r in rows], [(k, k, ".4g") for k in keys]))
        if getattr(args, "json", None):
            write_json(args.json, rows, interrupted=True)
            progress(f"wrote {args.json} ({len(rows)} rows)")
    progress(f"interrupted: {len(rows)} rows finished")
    return 130


def write_json(path, rows: list[dict], **extra) -> None:
    Path(path).write_text(json.dumps(_finite({"rows": rows, **extra}), indent=2) + "\n")


def pareto(points: list[tuple[float, float]]) -> list[bool]:
    """Which (cost, error) points no other point beats on both."""
    flags = []
    for i, (c, e) in enumerate(points):
        dominated = any((c2 <= c and e2 <= e) and (c2 < c or e2 < e) for j, (c2, e2) in enumerate(points) if j != i)
        flags.append(not dominated)
    return flags


@contextmanager
def figure(path, *args, **kwargs):
    """matplotlib subplots on the headless Agg backend; the figure is saved to `path` when the
    block ends and closed in any case."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(*args, **kwargs)
    try:
        yield fig, axes
        fig.tight_layout()
        fig.savefig(path, dpi=110)
    finally:
        plt.close(fig)


def plain_log_axis(ax, which: str = "x") -> None:
    """A log axis whose ticks read 2, 5, 20 rather than 2x10^0: ms and counts are read as numbers."""
    from matplotlib.ticker import FuncFormatter, LogLocator

    axis = ax.xaxis if which == "x" else ax.yaxis
    (ax.set_xscale if which == "x" else ax.set_yscale)("log")
    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_locator(LogLocator(subs=(2.0, 5.0)))
    axis.set_minor_formatter(FuncFormatter(lambda v, _: f"{v:g}"))


def report(rows: list[dict], table: str, plot, args) -> int:
    """What every `viewer bench` command ends with: the table, and JSON and a plot if asked."""
    print(table)
    if getattr(args, "json", None):
        write_json(args.json, rows)
        progress(f"wrote {args.json}")  # stderr: stdout carries only the table
    if getattr(args, "plot", None):
        plot(rows, args.plot)
        progress(f"wrote {args.plot}")
    return 0
