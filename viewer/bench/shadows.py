"""`viewer bench shadows [SCENES] --size WxH --json FILE --plot FILE.png`: shadow maps against
ray-traced shadows, and what they cost.

For each scene x map size x filter: the share of light-facing pixels whose shadow state
(visibility > 0.5) differs from Embree shadow rays cast from the ray-cast G-buffer, at least
2 px from a reference shadow edge (`wrong_interior`) and near one (`wrong_edges`); and the
milliseconds shadows add: the shadow_map pass plus what the lookup adds to screen_lighting,
against the same frame with shadows off, frames interleaved (fenced medians of one run), with
the frame's ratio.
"""

from __future__ import annotations

from pathlib import Path


from viewer.bench.common import Rows, figure, markdown_table, median_of, progress, renderer_session, report
from viewer.render.settings import Settings

MAP_SIZES = (512, 1024, 1536, 2048, 4096)
FILTERS = ("none", "bilinear", "pcf3", "pcf4")
SHARED = Path(__file__).resolve().parents[2].parent / "shared" / "assets"
DEFAULT_SCENES = ("demo:atrium", "demo:spheres", "shared:CornellBox/CornellBox-Original.obj")


def scene_specs(names) -> list[str]:
    out = []
    for n in names or DEFAULT_SCENES:
        if n.startswith("shared:"):
            path = SHARED / n[len("shared:"):]
            if not path.exists():
                progress(f"skipping {n}: ../shared/assets is not here")
                continue
            n = str(path)
        out.append(n)
    return out


def key_light(scene):
    lights = [l for l in scene.lights_at(0.0) if l.type == "directional" and l.intensity > 0]
    return max(lights, key=lambda l: max(l.color) * l.intensity) if lights else None


def settings_for(map_size: int, filt: str, enabled: bool = True, view: str = "final") -> Settings:
    s = Settings()
    s.render.view = view
    s.shadows.enabled = enabled
    s.shadows.map_size = map_size
    s.shadows.filter = filt
    return s


def measure_scene(renderer, spec: str, size, frames: int) -> list[dict]:
    from viewer.reference.shadows import compare, reference_shadows
    from viewer.scene import load_scene

    scene = load_scene(spec)
    light = key_light(scene)
    if light is None:
        progress(f"{spec}: no directional light, nothing to shadow")
        return []
    camera = scene.default_camera(size[0] / size[1])
    ref = reference_shadows(scene, camera, size, light.direction)
    off_settings = settings_for(2048, "pcf3", enabled=False)
    renderer.render(scene, camera, off_settings)
    default = Settings().shadows
    rows = Rows()
    for map_size in MAP_SIZES:
        for filt in FILTERS:
            frame = renderer.render(scene, camera, settings_for(map_size, filt, view="shadow"))
            c = compare(frame.target("shadow_visibility"), ref, frame.target("vdepth"))
            on_settings = settings_for(map_size, filt)
            renderer.render(scene, camera, on_settings)  # warm: the atlas of this size
            on, off = [], []
            for _ in range(frames):  # interleaved with shadows off: the machine's drift cancels
                off.append(renderer.render(scene, camera, off_settings))
                on.append(renderer.render(scene, camera, on_settings))
            ms = median_of(on, ["shadow_map"]) + median_of(on, ["screen_lighting"]) - median_of(off, ["screen_lighting"])
            rows.append({"scene": Path(spec).name if "/" in spec else spec, "map_size": map_size, "filter": filt,
                         "ms": ms, "shadow_map_ms": median_of(on, ["shadow_map"]), "frame_ms": median_of(on),
                         "frame_ratio": median_of(on) / max(median_of(off), 1e-9),
                         "wrong_interior": c["wrong_interior"], "wrong_edges": c["wrong_edges"],
                         "interior_pixels": c["interior_pixels"], "edge_pixels": c["edge_pixels"],
                         "cascades": on[-1].stats.get("shadow_cascades", 0),
                         "default": map_size == default.map_size and filt == default.filter})
            progress(f"{rows[-1]['scene']}: {map_size} {filt}: {ms:.1f} ms, wrong interior {c['wrong_interior']:.3%}, "
                     f"edges {c['wrong_edges']:.2%}")
    return rows


def main(args) -> int:
    from viewer.cli import parse_size

    size = parse_size(args.size)
    rows = Rows()
    with renderer_session(size) as r:
        for spec in scene_specs(args.scenes):
            rows += measure_scene(r, spec, size, args.frames)
    print(f"## Shadow maps against ray-traced shadows ({size[0]}x{size[1]}; ms: what shadows add, fenced medians "
          f"of {args.frames} frames)\n")
    return report(rows, markdown_table(rows, [("scene", "scene", "s"), ("map_size", "map", "d"), ("filter", "filter", "s"),
                                              ("cascades", "cascades", "d"), ("ms", "ms added", ".1f"),
                                              ("frame_ratio", "frame x", ".3f"), ("wrong_interior", "wrong interior", ".4%"),
                                              ("wrong_edges", "wrong near edges", ".2%"), ("default", "default", "")]),
                  _plot, args)


def _plot(rows, path) -> None:
    with figure(path, 1, 2, figsize=(10, 3.8)) as (fig, axes):
        for scene in dict.fromkeys(r["scene"] for r in rows):
            for filt, marker in zip(FILTERS, "os^D"):
                pts = [r for r in rows if r["scene"] == scene and r["filter"] == filt]
                for ax, key in zip(axes, ("wrong_interior", "wrong_edges")):
                    ax.plot([p["ms"] for p in pts], [p[key] * 100 for p in pts], marker=marker, label=f"{scene} {filt}")
        for ax, title in zip(axes, ("wrong state away from edges (%)", "wrong state near edges (%)")):
            ax.set_xlabel("ms added by shadows")
            ax.set_title(title)
        axes[1].legend(fontsize=6)
