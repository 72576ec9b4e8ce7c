"""The viewer beside the Khronos glTF Sample Viewer on the same files: its renders (made once with
../shared/tools/peers/khronos_viewer, 320x240, a uniform environment of radiance 1, looked at, kept
in tests/golden/khronos/ with the camera each used) against the viewer's render with the same camera,
environment, tone curve (Khronos PBR Neutral) and no lights. Pixels are compared inside the
geometry and away from edges (the Sample Viewer draws with MSAA, the viewer here without AA).

    python -m viewer.bench.sample_viewer assets/readme/spec_gloss_pairs.png [--assets ../shared/assets]

prints the table and writes the pairs: the Sample Viewer; the viewer (the extension's c_diff); the
viewer with materials.spec_gloss_diffuse = sample-viewer; the difference of the last from the first, x4.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

GOLDEN = Path(__file__).resolve().parents[2] / "tests" / "golden" / "khronos"
BACKGROUND = 64  # the --bg the renders used, 0..255 (the Sample Viewer's clear colour is not tone mapped)


def references(name: str = "specular_glossiness.json") -> dict:
    """{model: {"image", "camera_position", "camera_target"}} of the stored Sample Viewer renders."""
    return json.loads((GOLDEN / name).read_text())["models"]


def settings(spec_gloss_diffuse: str = "extension"):
    """The Sample Viewer's set-up in the viewer's settings: environment light alone (uniform,
    radiance 1), no filters, Khronos PBR Neutral."""
    from viewer.reference.tonemap import srgb_decode
    from viewer.render.settings import without_filters

    s = without_filters()
    s.lighting.environment = "uniform"
    s.lighting.directional = s.lighting.punctual = False
    s.render.tonemap = "neutral"
    s.materials.spec_gloss_diffuse = spec_gloss_diffuse
    # the background that the tone curve brings to the Sample Viewer's clear colour (Neutral
    # subtracts 0.04 above 0.08): the tiles then match at their edges
    s.render.background = (srgb_decode(BACKGROUND / 255.0) + 0.04,) * 3
    return s


def render_like(renderer, path: Path, ref: dict, spec_gloss_diffuse: str = "extension"):
    """(image RGB uint8, covered mask) of the file through the reference's camera (yfov 45 degrees)."""
    from viewer.scene import load_scene
    from viewer.scene.model import Camera

    scene = load_scene(str(path))
    scene.ambient_color, scene.ambient_intensity = (1.0, 1.0, 1.0), 1.0
    pos, target = np.asarray(ref["camera_position"], float), np.asarray(ref["camera_target"], float)
    d = float(np.linalg.norm(pos - target))
    camera = Camera(tuple(pos), tuple(target), (0.0, 1.0, 0.0), 45.0, d / 100.0, d * 100.0)
    frame = renderer.render(scene, camera, settings(spec_gloss_diffuse))
    return frame.image()[..., :3], frame.target("vdepth") > 0


def compare(ours: np.ndarray, theirs: np.ndarray, covered: np.ndarray) -> dict:
    """Mean and p99 of the per-pixel max channel difference (0..255) over the interior: covered
    in the viewer's frame, not background in the Sample Viewer's, and no edge within a pixel in either."""
    from scipy import ndimage

    a, b = ours.astype(np.int32), theirs.astype(np.int32)
    inside = ndimage.binary_erosion(covered, iterations=2) & (np.abs(b - BACKGROUND).max(axis=-1) > 0)
    for img in (a, b):  # a sharp change within a pixel: an edge of the geometry or of a texture
        g = img.max(axis=-1).astype(float)
        inside &= (ndimage.maximum_filter(g, 3) - ndimage.minimum_filter(g, 3)) < 24
    d = np.abs(a - b).max(axis=-1)[inside]
    return {"pixels": int(inside.sum()), "mean": float(d.mean()) if d.size else float("nan"),
            "p99": float(np.percentile(d, 99)) if d.size else float("nan")}


def twin_path(assets: Path, model: str) -> Path:
    return next((assets / model / "glTF-pbrSpecularGlossiness").glob("*.gltf"))


def main(argv=None) -> int:
    from PIL import Image

    from viewer.bench.common import markdown_table, renderer_session

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("out", help="the PNG of the pairs to write")
    p.add_argument("--assets", default=str(Path(__file__).resolve().parents[2].parent / "shared" / "assets"))
    args = p.parse_args(argv)
    rows, tiles = [], []
    with renderer_session((320, 240)) as r:
        for model, ref in references().items():
            theirs = np.asarray(Image.open(GOLDEN / ref["image"]).convert("RGB"))
            row, shown = {"model": model}, {}
            for mode in ("extension", "sample-viewer"):
                ours, covered = render_like(r, twin_path(Path(args.assets), model), ref, mode)
                c = compare(ours, theirs, covered)
                row.update({f"{mode} mean": c["mean"], f"{mode} p99": c["p99"], "pixels": c["pixels"]})
                shown[mode] = ours
            rows.append(row)
            diff = np.clip(np.abs(shown["sample-viewer"].astype(int) - theirs.astype(int)).max(axis=-1) * 4, 0, 255)
            tiles.append(np.concatenate([theirs, shown["extension"], shown["sample-viewer"],
                                         np.repeat(diff.astype(np.uint8)[..., None], 3, axis=-1)], axis=1))
    print(markdown_table(rows, [("model", "model", "s"), ("pixels", "pixels", "d"),
                                ("extension mean", "mean (extension's c_diff)", ".1f"), ("extension p99", "p99", ".0f"),
                                ("sample-viewer mean", "mean (Sample Viewer's diffuse)", ".1f"),
                                ("sample-viewer p99", "p99", ".0f")]))
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.concatenate(tiles, axis=0)).save(args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
