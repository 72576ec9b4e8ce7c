"""`viewer bench ao --tune`: fit screen-space AO's parameters against the ray-traced reference on
some views and report them on others, as XeGTAO was tuned against its path-traced ground truth.

The fitted parameters are XeGTAO's final value power (`ssao.power`: the estimate raised to it,
for what screen space sees too little of) and the tangent bias (`ssao.bias`), on a grid. The
objective is the mean over the held-in views of MAE / MAE of AO = 1 (the ratio the bench reports);
the held-out views (demo:interior, which was not looked at while fitting) say whether the fit
generalises. The default method (GTAO, 16 samples, blur, at full resolution as in the bench's
rows) is the one tuned.
"""

from __future__ import annotations

import itertools

import numpy as np

from viewer.bench.common import markdown_table, progress, renderer_session

HELD_IN = (("demo:atrium", "default"), ("demo:atrium", "arcade"), ("demo:cornell", "default"), ("demo:spheres", "default"))
HELD_OUT = (("demo:interior", "hall"), ("demo:interior", "door"))
POWERS = (1.0, 1.125, 1.25, 1.375, 1.5, 2.0)
BIASES = (0.01, 0.02, 0.03, 0.05)


def _views(specs):
    from viewer.bench.views import ao_views
    from viewer.scene import load_scene

    out = []
    for spec in dict.fromkeys(s for s, _ in specs):
        scene = load_scene(spec)
        for name, camera, _ in ao_views(scene, 16 / 9):
            if (spec, name) in specs:
                out.append((spec, name, scene, camera))
    return out


def tune(size=(320, 180), ref_samples: int = 256, powers=POWERS, biases=BIASES, log=progress) -> tuple[list[dict], dict]:
    """Rows (one per parameter pair: per-view ratios, held-in and held-out means) and the pick."""
    from viewer.bench.ao import ao_errors, ssao_frame, upsample_nearest
    from viewer.reference.ao import reference_ao
    from viewer.render.lighting.ao_params import ssao_radius
    from viewer.render.settings import Settings

    views = _views(HELD_IN + HELD_OUT)
    refs = {}
    for spec, name, scene, camera in views:
        refs[(spec, name)] = reference_ao(scene, camera, size, ssao_radius(scene, Settings()), ref_samples).ao
    rows = []
    with renderer_session(size) as renderer:
        for power, bias in itertools.product(powers, biases):
            s = Settings()
            s.ssao.power, s.ssao.bias = float(power), float(bias)
            s.ssao.resolution = "full"  # as the bench's rows (auto is half on software GL)
            row = {"power": float(power), "bias": float(bias)}
            for spec, name, scene, camera in views:
                _, ao, covered = ssao_frame(renderer, scene, camera, s, 1)
                ref = refs[(spec, name)]
                if ao.shape != ref.shape:
                    ao = upsample_nearest(ao, ref.shape)
                e = ao_errors(ao, ref, covered)
                row[f"{spec}/{name}"] = e["ratio"]
                row[f"{spec}/{name} bias"] = e["bias"]
            row["held_in"] = float(np.mean([row[f"{s}/{n}"] for s, n in HELD_IN]))
            row["held_out"] = float(np.mean([row[f"{s}/{n}"] for s, n in HELD_OUT]))
            rows.append(row)
            log(f"power {power:g}, bias {bias:g}: held-in {row['held_in']:.3f}, held-out {row['held_out']:.3f}")
    best = min(rows, key=lambda r: r["held_in"])
    return rows, best


def report_text(rows: list[dict], best: dict) -> str:
    views = [f"{s}/{n}" for s, n in HELD_IN + HELD_OUT]
    cols = [("power", "power", ".2f"), ("bias", "bias", ".2f"), ("held_in", "held-in mean ratio", ".3f"),
            ("held_out", "held-out mean ratio", ".3f")] + [(v, v, ".2f") for v in views]
    default = next((r for r in rows if r["power"] == 1.0 and r["bias"] == 0.02), rows[0])
    return ("### Tuning GTAO 16 + blur against ray-traced AO (ratio = MAE / MAE of AO = 1)\n\n"
            f"held in: {', '.join(f'{s} {n}' for s, n in HELD_IN)}; held out: {', '.join(f'{s} {n}' for s, n in HELD_OUT)}\n\n"
            + markdown_table(rows, cols)
            + f"\n\nfitted on the held-in views: power {best['power']:g}, bias {best['bias']:g}: held-in "
              f"{best['held_in']:.3f} (default {default['held_in']:.3f}), held-out {best['held_out']:.3f} "
              f"(default {default['held_out']:.3f}); held-out bias "
            + ", ".join(f"{n} {best[f'{s}/{n} bias']:+.4f}" for s, n in HELD_OUT))


def main(args) -> int:
    from viewer.bench.common import report
    from viewer.cli import parse_size

    rows, best = tune(parse_size(args.size), args.ref_samples)
    return report(rows, report_text(rows, best), lambda *_: None, args)
