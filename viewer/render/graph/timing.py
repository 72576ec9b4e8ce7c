"""Milliseconds per pass.

On software GL (llvmpipe) the GL timer queries are meaningless, since rasterisation runs on
background threads; there a pass is timed by the wall clock between two ctx.finish() fences.
Fences cost 3-7 % of a frame and stop the CPU from running ahead, so they are set only when
profiling (`profile.fence`, which `viewer render --stats` and the benches turn on); otherwise no
pass is timed and the caller times whole frames. On a GPU, each pass runs inside a timer query
and the results are read once, after the whole frame has been submitted.
"""

from __future__ import annotations

import time
from contextlib import contextmanager

import moderngl

from viewer.render.gpu.context import is_software

METHODS = ("auto", "fence", "query", "off")


class PassTimer:
    def __init__(self, ctx: moderngl.Context, method: str = "auto"):
        self.ctx = ctx
        self.requested = method
        self.method = ("fence" if is_software(ctx) else "query") if method == "auto" else method
        self._queries: dict[str, moderngl.Query] = {}
        self._pending: list[str] = []
        self.ms: dict[str, float] = {}

    @property
    def label(self) -> str:
        return {"fence": "finish()-fenced wall time (software GL)", "query": "GL timer queries (GPU time)",
                "off": "per-pass times off (turn on profile.fence); whole frames only"}[self.method]

    def begin_frame(self, fence: bool = True) -> None:
        """`fence`: the frame's profile.fence; on software GL, with method auto, it decides."""
        if self.requested == "auto" and is_software(self.ctx):
            self.method = "fence" if fence else "off"
        self.ms = {}
        self._pending = []

    @contextmanager
    def measure(self, name: str):
        if self.method == "fence":
            self.ctx.finish()
            t0 = time.perf_counter()
            yield
            self.ctx.finish()
            self.ms[name] = (time.perf_counter() - t0) * 1e3
        elif self.method == "query":
            q = self._queries.get(name)
            if q is None:
                q = self._queries[name] = self.ctx.query(time=True)
            with q:
                yield
            self._pending.append(name)
        else:
            yield

    def end_frame(self) -> None:
        """Read the frame's timer queries (this waits for the GPU to finish the frame)."""
        for name in self._pending:
            self.ms[name] = self._queries[name].elapsed / 1e6
        self._pending = []

    def release(self) -> None:
        for q in self._queries.values():
            q.release()
        self._queries.clear()
