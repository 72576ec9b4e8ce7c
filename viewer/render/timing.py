"""Milliseconds per pass.

On software GL (llvmpipe) the GL timer queries are meaningless, since rasterisation runs on
background threads; there each pass is fenced with ctx.finish() and timed by the wall clock.
On a real GPU, timer queries measure GPU time without stalling the pipeline between passes.
"""

from __future__ import annotations

import time
from contextlib import contextmanager

import moderngl

from viewer.render.context import is_software

METHODS = ("auto", "fence", "query", "off")


class PassTimer:
    def __init__(self, ctx: moderngl.Context, method: str = "auto"):
        self.ctx = ctx
        if method == "auto":
            method = "fence" if is_software(ctx) else "query"
        self.method = method
        self._queries: dict[str, moderngl.Query] = {}
        self.ms: dict[str, float] = {}

    @property
    def label(self) -> str:
        return {"fence": "finish()-fenced wall time (software GL)", "query": "GL timer queries (GPU time)",
                "off": "not measured"}[self.method]

    def begin_frame(self) -> None:
        self.ms = {}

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
            self.ms[name] = q.elapsed / 1e6
        else:
            yield

    def release(self) -> None:
        for q in self._queries.values():
            q.release()
        self._queries.clear()
