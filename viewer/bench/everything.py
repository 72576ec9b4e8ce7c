"""`viewer bench all --out DIR`: every benchmark, one after the other, into one report.

Each runs through its own command line (so with its own defaults), writing DIR/NAME.json and
DIR/NAME.png; DIR/report.md gathers the tables and the plots, with the machine they ran on.
`--quick` runs each at a small size with few frames: a check that everything works on this
machine in a couple of minutes, not numbers to quote.
"""

from __future__ import annotations

import contextlib
import io
import platform
import time
from pathlib import Path

BENCHES = [
    ("precision", "G-buffer precision and memory", [], ["--size", "320x180"]),
    ("stability", "Hard cases: finiteness and error bounds", [], []),
    ("ao", "Ambient occlusion against ray-traced AO", [], ["--size", "320x180", "--frames", "2", "--samples", "8,16", "--ref-samples", "64"]),
    ("lights", "Many lights: volumes, tiled and forward", [], ["--size", "320x180", "--frames", "2", "--counts", "1,64,256"]),
    ("filters", "Filters against their references", [], ["--size", "320x180", "--frames", "2", "--orbit-frames", "4"]),
    ("converge", "Still frames that converge: error against frames and ms", [], ["--size", "160x90"]),
    ("shadows", "Shadow maps against ray-traced shadows", [], ["demo:atrium", "--size", "320x180", "--frames", "1"]),
    ("ibl", "Image-based lighting against its references", [], ["--size", "320x180", "--frames", "2"]),
    ("plan", "What the scene-driven plan saves", [], ["--size", "320x180", "--frames", "2"]),
    ("frame", "What a frame costs, in calibration units", [],
     ["--size", "320x180", "--frames", "2", "--window-seconds", "0", "--instances", "100,1000"]),
    ("soak", "Soak: GL objects and memory over a long run", [], ["--frames", "600", "--toggle-every", "20", "--resize-every", "100"]),
]


def machine() -> str:
    from viewer.render.gpu.context import create_headless_context, release_context

    ctx = create_headless_context()
    try:
        gl = f"{ctx.info.get('GL_RENDERER', '?')} ({ctx.info.get('GL_VERSION', '?')})"
    finally:
        release_context(ctx)
    return f"{platform.node()}, {platform.processor() or platform.machine()}, Python {platform.python_version()}, {gl}"


def main(args) -> int:
    from viewer.cli import main as cli

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    sections = [f"# Deferred viewer: benchmark report\n\n{time.strftime('%Y-%m-%d %H:%M')} on {machine()}"
                + (" (--quick: small sizes and few frames, for a check, not for quoting)" if args.quick else "") + "\n"]
    failed = []
    for name, title, full, quick in BENCHES:
        argv = ["bench", name, *(quick if args.quick else full), "--json", str(out / f"{name}.json"), "--plot", str(out / f"{name}.png")]
        buf = io.StringIO()
        t0 = time.perf_counter()
        print(f"viewer {' '.join(argv)}", flush=True)
        with contextlib.redirect_stdout(buf):
            code = cli(argv)
        seconds = time.perf_counter() - t0
        text = "\n".join(l for l in buf.getvalue().splitlines() if not l.startswith("wrote "))
        if code:
            failed.append(name)
        status = "" if code == 0 else f" — exit code {code}"
        sections.append(f"## {title}\n\n`viewer {' '.join(argv[:-4])}` ({seconds:.0f} s){status}\n\n{text}\n\n![{name}]({name}.png)\n")
        print(f"  done in {seconds:.0f} s{status}", flush=True)
        if code == 130:  # Ctrl-C: the bench kept its finished rows; stop here, with the report so far
            break
    (out / "report.md").write_text("\n".join(sections))
    print(f"wrote {out / 'report.md'}")
    return 130 if code == 130 else (1 if failed else 0)
