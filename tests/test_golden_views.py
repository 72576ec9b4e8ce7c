"""Golden images: every view of demo:atrium at 192x108 (the reference AO views with 64 rays/px), compared with a stored PNG that a person
looked at. Tolerance: at most 0.5 % of channel values differ by more than 2/255, and the
mean absolute difference is at most 0.5/255. A failure writes the image, the golden and a
diff (x16) to tests/_failures/. Regenerate with UPDATE_GOLDEN=1, then look at every PNG."""

from __future__ import annotations

import copy
import os
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from conftest import diff_image, save_failure, scene
from viewer.render.settings import Settings
from viewer.render.graph.views import view_names

GOLDEN = Path(__file__).resolve().parent / "golden"
SIZE = (192, 108)
MAX_OUTLIER_SHARE = 0.005
OUTLIER = 2
MAX_MEAN = 0.5


def check_golden(name: str, image: np.ndarray) -> None:
    path = GOLDEN / f"{name}.png"
    if os.environ.get("UPDATE_GOLDEN"):
        GOLDEN.mkdir(exist_ok=True)
        Image.fromarray(image).save(path)
        pytest.skip(f"wrote {path}: look at it before committing")
    assert path.exists(), f"no golden image {path}; run with UPDATE_GOLDEN=1 and look at the result"
    golden = np.asarray(Image.open(path).convert("RGB"))
    assert golden.shape == image.shape
    d = np.abs(golden.astype(int) - image.astype(int))
    share = float((d > OUTLIER).mean())
    mean = float(d.mean())
    if share > MAX_OUTLIER_SHARE or mean > MAX_MEAN:
        out = save_failure(f"golden_{name}", actual=image, golden=golden, diff=diff_image(image, golden))
        pytest.fail(f"{name}: {share:.2%} of values differ by more than {OUTLIER}/255, mean {mean:.3f}/255; see {out}")


@pytest.mark.parametrize("view", view_names())
def test_view_matches_golden(make_renderer, view):
    s = Settings()
    s.render.view = view
    sc = scene("demo:atrium")
    inputs = {}
    if view in ("ao_reference", "ao_error"):
        from viewer.reference.ao import reference_ao
        from viewer.render.lighting.ao_params import ssao_radius

        cam = sc.default_camera(SIZE[0] / SIZE[1])
        inputs["ao_reference"] = reference_ao(sc, cam, SIZE, ssao_radius(sc, s), 64, use_cache=False, progress=False).ao
    motion = {}
    if view == "velocity":  # the camera slides 0.4 m to the right over the shutter
        cam = sc.default_camera(SIZE[0] / SIZE[1])
        prev = copy.copy(cam)
        prev.position = tuple(np.add(cam.position, (0.0, 0.0, 0.4)))
        prev.target = tuple(np.add(cam.target, (0.0, 0.0, 0.4)))
        motion = {"shutter": 0.1, "previous_camera": prev}
    if view == "ao_baked":  # the lightmap, coarse (4 texels per R) so that the bake takes a second
        s.ssao.baked, s.ssao.baked_texels = True, 4.0
    if view == "depth2":
        s.ssao.layers = 2
    r = make_renderer(SIZE)
    if view == "refined":  # still-frame refinement: four jittered frames averaged
        for _ in range(3):
            r.render(sc, None, s, refine=True)
        motion = {"refine": True}
    frame = r.render(sc, None, s, inputs=inputs, **motion)
    image = frame.image()
    assert image.std() > 3.0, "a view must show something"
    check_golden(f"atrium_{view}", image)
