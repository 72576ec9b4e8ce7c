"""`viewer bench soak --frames N`: a long run that must not leak.

The scene's lights animate every frame; every `toggle_every` frames the next variant of the
settings is applied (views, lighting techniques, effects on and off), and every `resize_every`
frames the image changes size. GL objects (counted by the driver, viewer/render/graph/diagnostics.py)
and the process's resident memory are sampled along the way. `start` is measured once every
variant and size has been seen (shaders compiled, pools grown), in the first configuration;
`end` after the last frame, back in that configuration. The drift must be 0 GL objects and
under 5 % of RSS.
"""

from __future__ import annotations

import time

from viewer.bench.common import figure, markdown_table, progress, report

VARIANTS = [
    {},
    {"render.view": "albedo"},
    {"lighting.technique": "tiled"},
    {"render.view": "gbuffer"},
    {"ssao.enabled": False, "bloom.enabled": False},
    {"render.view": "lights"},
    {"lighting.technique": "forward", "aa.mode": "fxaa"},
    {"render.view": "tiles", "lighting.technique": "tiled"},
    {"motion_blur.enabled": False, "aa.mode": "none"},
    {"render.view": "ao", "ssao.method": "hemisphere", "ssao.resolution": "half"},
    {"render.view": "velocity"},
    {"gbuffer.position_target": True, "render.view": "position"},
]
SIZES = [(320, 180), (256, 144), (400, 225), (97, 61)]
RSS_DRIFT_LIMIT = 0.05


def rss_bytes() -> int:
    """Resident set size of this process (Linux /proc; 0 where unavailable)."""
    try:
        with open("/proc/self/statm") as f:
            pages = int(f.read().split()[1])
        import os

        return pages * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        return 0


def settings_for(k: int):
    from viewer.render.settings import Settings, set_value

    s = Settings()
    for key, value in VARIANTS[k % len(VARIANTS)].items():
        set_value(s, key, value, "soak")
    return s


def run(spec="demo:atrium?lights=256", frames=10000, toggle_every=100, resize_every=500, log=progress) -> dict:
    from viewer.render.gpu.context import create_headless_context, release_context
    from viewer.render.graph.diagnostics import gl_object_counts
    from viewer.render.renderer import Renderer
    from viewer.scene import load_scene

    scene = load_scene(spec)
    ctx = create_headless_context()
    renderer = Renderer(ctx, SIZES[0])
    samples = []
    # Warm-up: every variant at every size once, so that what is cached (programs, VAOs) exists.
    for size in SIZES:
        renderer.resize(size)
        for k in range(len(VARIANTS)):
            renderer.render(scene, None, settings_for(k), time=0.0)
    renderer.resize(SIZES[0])
    renderer.render(scene, None, settings_for(0), time=0.0)
    start = {"gl": gl_object_counts(ctx), "rss": rss_bytes()}
    t0 = time.perf_counter()
    variant = size_index = 0
    done, stopped = 0, False
    try:
        try:
            for i in range(frames):
                if i and i % resize_every == 0:
                    size_index += 1
                    renderer.resize(SIZES[size_index % len(SIZES)])
                if i and i % toggle_every == 0:
                    variant += 1
                renderer.render(scene, None, settings_for(variant), time=i / 60.0)
                done = i + 1
                if i % toggle_every == 0 or i == frames - 1:
                    samples.append({"frame": i, "rss_mib": rss_bytes() / 2**20, "gl_objects": sum(gl_object_counts(ctx).values())})
                if log and i and i % 1000 == 0:
                    log(f"frame {i}: RSS {samples[-1]['rss_mib']:.1f} MiB, {samples[-1]['gl_objects']} GL objects")
        except KeyboardInterrupt:  # Ctrl-C: judge the frames drawn so far, and say so
            stopped = True
            if log:
                log(f"interrupted after {done} frames: the drift below is over those")
        frames = done
        seconds = time.perf_counter() - t0
        renderer.resize(SIZES[0])
        renderer.render(scene, None, settings_for(0), time=0.0)
        end = {"gl": gl_object_counts(ctx), "rss": rss_bytes()}
    finally:
        renderer.release()
        release_context(ctx)
    gl_drift = {k: end["gl"][k] - start["gl"][k] for k in start["gl"] if end["gl"][k] != start["gl"][k]}
    rss_drift = (end["rss"] - start["rss"]) / max(start["rss"], 1)
    return {"scene": spec, "frames": frames, "seconds": seconds, "start_gl": start["gl"], "end_gl": end["gl"],
            "gl_drift": gl_drift, "start_rss_mib": start["rss"] / 2**20, "end_rss_mib": end["rss"] / 2**20,
            "rss_drift": rss_drift, "ok": not gl_drift and rss_drift < RSS_DRIFT_LIMIT, "samples": samples,
            "interrupted": stopped}


def rows_of(result: dict) -> list[dict]:
    return [{"measure": "GL objects", "start": sum(result["start_gl"].values()), "end": sum(result["end_gl"].values()),
             "drift": ", ".join(f"{k} {v:+d}" for k, v in result["gl_drift"].items()) or "0", "limit": "0"},
            {"measure": "RSS MiB", "start": round(result["start_rss_mib"], 1), "end": round(result["end_rss_mib"], 1),
             "drift": f"{result['rss_drift']:+.2%}", "limit": f"< {RSS_DRIFT_LIMIT:.0%}"}]


def table(result: dict) -> str:
    cols = [("measure", "", ""), ("start", "start", ""), ("end", "end", ""), ("drift", "drift", ""), ("limit", "limit", "")]
    head = (f"{result['scene']}, {result['frames']} frames in {result['seconds']:.0f} s "
            f"({result['seconds'] / max(result['frames'], 1) * 1e3:.1f} ms each): {'ok' if result['ok'] else 'LEAKS'}\n\n")
    return head + markdown_table(rows_of(result), cols)


def plot(rows, path) -> None:
    samples = rows[0]["samples"]
    with figure(path, figsize=(9, 3.6)) as (fig, ax):
        frames = [s["frame"] for s in samples]
        every = frames[1] - frames[0] if len(frames) > 1 else 0  # toggle_every (20 with --quick)
        rss = ax.plot(frames, [s["rss_mib"] for s in samples], color="tab:blue", label="RSS (MiB, left)")
        ax.set_xlabel(f"frame (samples every {every}; frame 0 is after the warm-up)")
        ax.set_ylabel("RSS (MiB)", color="tab:blue")
        ax2 = ax.twinx()
        # The count moves with the settings variant (each plan allocates its own targets); what must hold
        # is that the same variant at the same size comes back to the same count.
        gl = ax2.plot(frames, [s["gl_objects"] for s in samples], color="tab:orange", label="GL objects (right)")
        ax2.set_ylabel("GL objects", color="tab:orange")
        ax.legend(rss + gl, [line.get_label() for line in rss + gl], loc="upper center", bbox_to_anchor=(0.5, -0.22),
                  ncol=2, fontsize=8, frameon=False)
        ax.set_title("soak: memory and GL objects while toggling views, effects and sizes")


def main(args) -> int:
    result = run(args.scene, args.frames, args.toggle_every, args.resize_every)
    report([result], table(result), plot, args)
    if result["interrupted"]:
        return 130
    return 0 if result["ok"] else 1
