"""`viewer bench plan`: what pruning the frame plan saves, scene by scene.

Each scene is rendered with the pruned plan and with every pass forced on (plan.prune = false,
which keeps only what the settings disable), in the same renderer session, alternating so that
both see the same machine load. The table gives the median fenced frame ms of each, their ratio,
the passes pruning skipped, the memory of both plans' targets and buffers, and the largest pixel
difference between the two images (pruning must never change the image: at most 1/255).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from viewer.bench.common import Rows, figure, markdown_table, progress, renderer_session, report

# Scenes that need few effects, then scenes that need many. Real scenes come from ../shared/assets
# next to the working directory's repository and are skipped, with a note, where it is absent.
DEFAULT_SCENES = ("demo:spheres?lights=1", "shared:Box/glTF/Box.gltf", "shared:DamagedHelmet/glTF-Binary/DamagedHelmet.glb",
                  "demo:cornell", "shared:BoxAnimated/glTF-Binary/BoxAnimated.glb", "demo:atrium?lights=256")
COLUMNS = [("scene", "scene", ""), ("pruned_ms", "pruned ms", ".1f"), ("full_ms", "forced-on ms", ".1f"),
           ("speedup", "forced / pruned", ".2f"), ("passes_skipped", "passes skipped", "d"), ("skipped", "which", ""),
           ("pruned_mib", "pruned MiB", ".1f"), ("full_mib", "forced MiB", ".1f"), ("max_diff", "max diff /255", "d")]


def resolve(spec: str) -> str | None:
    """A scene argument: `shared:REL` names a file under ../shared/assets (None where absent)."""
    if not spec.startswith("shared:"):
        return spec
    for root in (Path.cwd(), Path(__file__).resolve().parents[2]):
        path = root.parent / "shared" / "assets" / spec[len("shared:"):]
        if path.exists():
            return str(path)
    return None


def measure(renderer, scene, frames: int) -> dict:
    from viewer.render.settings import Settings

    pruned, full = Settings(), Settings()
    full.plan.prune = False
    camera = scene.default_camera(renderer.size[0] / renderer.size[1])
    ms = {"pruned": [], "full": []}
    images, plans = {}, {}
    for i in range(frames + 1):  # the first round warms both up
        for name, settings in (("pruned", pruned), ("full", full)):
            frame = renderer.render(scene, camera, settings)
            if i:
                ms[name].append(frame.total_ms)
            if i == frames:  # read back before the other plan renders over the targets
                images[name], plans[name] = frame.image(), frame.plan
    skipped = [s.name for s in plans["pruned"].skipped if plans["full"].step(s.name).runs]
    pruned_ms, full_ms = float(np.median(ms["pruned"])), float(np.median(ms["full"]))
    return {"pruned_ms": pruned_ms, "full_ms": full_ms, "speedup": full_ms / max(pruned_ms, 1e-9),
            "passes_skipped": len(skipped), "skipped": ", ".join(skipped) or "-",
            "pruned_mib": plans["pruned"].total_bytes / 2**20, "full_mib": plans["full"].total_bytes / 2**20,
            "max_diff": int(np.abs(images["pruned"].astype(int) - images["full"].astype(int)).max())}


def run(specs, size=(1280, 720), frames=5, log=progress) -> list[dict]:
    from viewer.scene import load_scene

    rows = Rows()
    with renderer_session(size) as renderer:
        for spec in specs:
            path = resolve(spec)
            if path is None:
                log(f"skipped {spec}: ../shared/assets is not here")
                continue
            scene = load_scene(path)
            row = {"scene": spec.split("/")[-1] if spec.startswith("shared:") else spec, "size": f"{size[0]}x{size[1]}"}
            row.update(measure(renderer, scene, frames))
            rows.append(row)
            log(f"{row['scene']}: pruned {row['pruned_ms']:.1f} ms, forced {row['full_ms']:.1f} ms")
    return rows


def table(rows) -> str:
    return markdown_table(rows, COLUMNS)


def plot(rows, path) -> None:
    with figure(path, figsize=(9, 4.2)) as (fig, ax):
        y = np.arange(len(rows))
        ax.barh(y + 0.2, [r["full_ms"] for r in rows], 0.4, label="every pass forced on")
        ax.barh(y - 0.2, [r["pruned_ms"] for r in rows], 0.4, label="pruned plan")
        for k, r in enumerate(rows):
            ax.annotate(f"x{r['speedup']:.2f}, {r['passes_skipped']} skipped", (r["pruned_ms"], k - 0.2),
                        textcoords="offset points", xytext=(4, -3), fontsize=8)
        ax.set_yticks(y, [r["scene"] for r in rows])
        ax.invert_yaxis()
        ax.set_xlabel(f"frame ms (median, fenced) at {rows[0]['size'] if rows else ''}")
        ax.set_title("what the scene-driven plan saves (the images are equal)")
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, frameon=False)
        ax.grid(True, axis="x", alpha=0.3)


def main(args) -> int:
    from viewer.cli import parse_size

    rows = run(args.scenes or DEFAULT_SCENES, parse_size(args.size), args.frames)
    return report(rows, table(rows), plot, args)
