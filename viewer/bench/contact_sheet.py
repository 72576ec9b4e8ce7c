"""A contact sheet of every scene in ../shared/assets as the viewer renders it (default settings,
the file's own camera or the framing one, at a third of each animation), named under each tile.

    python -m viewer.bench.contact_sheet assets/readme/shared_assets.png [--assets ../shared/assets]
"""

from __future__ import annotations

import argparse
import glob
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

TILE = (240, 180)
COLUMNS = 6


def scene_files(root: Path) -> list[tuple[str, Path]]:
    """(name, file) of every glTF (the first variant of each model) and OBJ under `root`."""
    out = []
    for folder in sorted(p for p in root.iterdir() if p.is_dir()):
        files = sorted(glob.glob(str(folder / "glTF*" / "*.gl*"))) or sorted(glob.glob(str(folder / "*.obj")))
        if files:
            out.append((folder.name, Path(files[0])))
    return out


def render_sheet(root: Path, out: Path) -> Path:
    from viewer.render.gpu.context import create_headless_context, release_context
    from viewer.render.renderer import Renderer
    from viewer.render.settings import Settings
    from viewer.scene import load_scene

    ctx = create_headless_context()
    renderer = Renderer(ctx, TILE)
    tiles = []
    try:
        for name, path in scene_files(root):
            scene = load_scene(str(path))
            t = scene.node_graph.duration / 3.0 if scene.node_graph is not None and scene.node_graph.animated else 0.0
            image = Image.fromarray(renderer.render(scene, None, Settings(), time=t).image())
            ImageDraw.Draw(image).text((6, TILE[1] - 16), name + (f"  t={t:.2g}s" if t else ""), fill=(20, 20, 20))
            tiles.append(np.asarray(image))
    finally:
        renderer.release()
        release_context(ctx)
    while len(tiles) % COLUMNS:  # the last row filled with the background (a tile's corner pixel)
        tiles.append(np.broadcast_to(tiles[0][:1, :1], tiles[0].shape).copy())
    rows = [np.concatenate(tiles[i:i + COLUMNS], axis=1) for i in range(0, len(tiles), COLUMNS)]
    out.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.concatenate(rows, axis=0)).save(out)
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("out", help="the PNG to write")
    p.add_argument("--assets", default=str(Path(__file__).resolve().parents[2].parent / "shared" / "assets"))
    args = p.parse_args(argv)
    print(render_sheet(Path(args.assets), Path(args.out)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
