"""`viewer bench lights`: frame time against light count for light volumes, tiled and forward.

For each light count the scene is a demo with that many animated lights (`demo:NAME?lights=N`),
rendered with the scene's default settings (every effect on, as the viewer starts) while the
lights move. Per technique and count: the whole frame's ms (median of fenced frames), the
Python CPU ms per frame of the light path (animate, pack, cull, upload), and the overlap: the
mean, over covered pixels, of how many lights have that pixel's surface point in range (exact,
from the G-buffer's positions, spot cones included). Forward stops once it is more than 10x
slower than the best technique at the same count.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from viewer.bench.common import Rows, figure, markdown_table, plain_log_axis, progress, renderer_session, report, summed_ms
from viewer.errors import ViewerError

TECHNIQUES = ("volumes", "tiled", "forward")
COUNTS = (1, 16, 64, 256, 1024, 4096)
FORWARD_STOP = 10.0
COLUMNS = [("technique", "technique", ""), ("lights", "lights", "d"), ("frame_ms", "frame ms", ".1f"),
           ("lighting_ms", "lighting ms", ".1f"), ("cpu_ms", "Python ms", ".3f"), ("overlap", "overlap", ".2f"),
           ("vs_one_light", "x 1-light frame", ".2f"), ("note", "note", "")]
LIGHTING_PASSES = ("light_volumes", "light_tiles", "tiled_lighting", "forward")


def overlap(positions: np.ndarray, lights) -> float:
    """Mean number of lights whose range (and cone, for spots) contains each covered point."""
    p = positions[np.isfinite(positions[..., 0])].astype(np.float64)
    if len(p) == 0 or len(lights) == 0:
        return 0.0
    from viewer.render.lighting.lights import effective_range

    rng = effective_range((lights.color * lights.intensity[:, None]).max(axis=1), lights.range)
    tree = cKDTree(p)
    points = ~lights.is_spot
    total = int(np.sum(tree.query_ball_point(lights.position[points], rng[points], return_length=True))) if points.any() else 0
    for i in np.nonzero(lights.is_spot)[0]:
        idx = tree.query_ball_point(lights.position[i], rng[i])
        if idx:
            v = p[idx] - lights.position[i]
            v /= np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1e-30)
            total += int(np.sum(v @ lights.direction[i] >= np.cos(lights.outer[i])))
    return total / len(p)


def measure(renderer, scene, settings, frames: int, dt: float = 1.0 / 60.0) -> dict:
    """Medians over `frames` animated frames (after one warm-up frame)."""
    totals, lighting, cpu = [], [], []
    for i in range(frames + 1):
        frame = renderer.render(scene, None, settings, time=i * dt)
        if i:
            totals.append(frame.total_ms)
            lighting.append(summed_ms(frame, LIGHTING_PASSES))
            cpu.append(frame.stats.get("light_cpu_ms", 0.0))
    return {"frame_ms": float(np.median(totals)), "lighting_ms": float(np.median(lighting)), "cpu_ms": float(np.median(cpu))}


def run(base: str = "demo:atrium", counts=COUNTS, size=(1280, 720), frames: int = 5, techniques=TECHNIQUES, log=progress):
    from viewer.render.gpu.export import gbuffer_arrays
    from viewer.render.settings import Settings
    from viewer.scene import load_scene
    from viewer.scene.demos import DEMO_OPTIONS

    if not base.startswith("demo:") or "lights" not in DEMO_OPTIONS.get(base[5:].split("?")[0], {}):
        raise ViewerError(f"bench lights needs a demo scene that takes ?lights=N ({', '.join('demo:' + d for d, o in DEMO_OPTIONS.items() if 'lights' in o)})", base)
    rows = Rows()
    one_light: dict[str, float] = {}
    forward_stopped = None
    with renderer_session(size) as renderer:
        for n in counts:
            scene = load_scene(f"{base}?lights={n}")
            probe = Settings()
            probe.render.view = "albedo"
            ov = overlap(gbuffer_arrays(renderer.render(scene, None, probe))["position"], scene.punctual_at(0.0))
            best = None
            for technique in techniques:
                if technique == "forward" and forward_stopped is not None:
                    rows.append({"technique": technique, "lights": int(n), "frame_ms": float("nan"), "lighting_ms": float("nan"),
                                 "cpu_ms": float("nan"), "overlap": ov, "vs_one_light": float("nan"),
                                 "note": f"not run: > {FORWARD_STOP:g}x the best from {forward_stopped} lights"})
                    continue
                s = Settings()
                s.lighting.technique = technique
                m = measure(renderer, scene, s, frames)
                if n == counts[0]:
                    one_light[technique] = m["frame_ms"]
                note = ""
                if technique != "forward":
                    best = m["frame_ms"] if best is None else min(best, m["frame_ms"])
                elif best is not None and m["frame_ms"] > FORWARD_STOP * best:
                    forward_stopped = n
                    note = f"{m['frame_ms'] / best:.1f}x the best: forward stops here"
                elif best is not None:
                    note = f"{m['frame_ms'] / best:.1f}x the best"
                base_ms = one_light.get(technique)
                rows.append({"technique": technique, "lights": int(n), **m, "overlap": ov,
                             "vs_one_light": m["frame_ms"] / base_ms if base_ms else float("nan"), "note": note})
                log(f"{technique:8s} {n:5d} lights: {m['frame_ms']:8.1f} ms frame, {m['lighting_ms']:8.1f} ms lighting, "
                    f"{m['cpu_ms']:.3f} ms Python, overlap {ov:.2f}")
    return rows


def table(rows) -> str:
    return markdown_table(rows, COLUMNS)


def plot(rows, path) -> None:
    with figure(path, figsize=(6.4, 4.4)) as (fig, ax):
        for technique in dict.fromkeys(r["technique"] for r in rows):
            pts = [(r["lights"], r["frame_ms"]) for r in rows if r["technique"] == technique and np.isfinite(r["frame_ms"])]
            if pts:
                ax.plot(*zip(*pts), marker="o", label=f"{technique} (frame)")
            lpts = [(r["lights"], r["lighting_ms"]) for r in rows if r["technique"] == technique and np.isfinite(r["lighting_ms"])]
            if lpts and technique != "forward":
                ax.plot(*zip(*lpts), marker=".", linestyle=":", label=f"{technique} (its lighting passes)")
        plain_log_axis(ax, "x")
        plain_log_axis(ax, "y")
        ax.set_xlabel("lights")
        ax.set_ylabel("ms (median, fenced)")
        ax.set_title(f"{rows[0]['scene'] if 'scene' in rows[0] else ''} frame time against light count")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)


def main(args) -> int:
    from viewer.cli import parse_size

    counts = tuple(int(v) for v in args.counts.split(","))
    rows = run(args.scene, counts, parse_size(args.size), args.frames)
    for r in rows:
        r["scene"] = args.scene
    return report(rows, table(rows), plot, args)
