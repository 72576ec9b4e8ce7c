"""The specular-glossiness twins of ../shared/assets against the Khronos glTF Sample Viewer's renders
of the same files (tests/golden/khronos/, made with ../shared/tools/peers/khronos_viewer and looked at):
same camera, a uniform environment of radiance 1, Khronos PBR Neutral. Interior pixels only (the
Sample Viewer draws with MSAA). See viewer/bench/sample_viewer.py and the README's pairs.

The Sample Viewer (1.1) draws a spec-gloss diffuse as it is, where the extension defines c_diff =
diffuse x (1 - max(specular)); with materials.spec_gloss_diffuse = sample-viewer the viewer matches
it (Box exactly, BoxAnimated within 1/255, the engine's interior within 3/255 on average), and with
the extension's c_diff it is darker by what that factor predicts. BoxTextured is left out: the
Sample Viewer samples the spec-gloss diffuse texture as linear, not sRGB (its gltfTextureInfo
default), which lifts its greys from 216 to 232.
"""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from conftest import diff_image, save_failure, shared_asset
from viewer.bench import sample_viewer as sv

BOUNDS = {"Box": 0.5, "BoxAnimated": 1.5, "2CylinderEngine": 4.0}  # mean /255 of the interior, sample-viewer diffuse


@pytest.mark.parametrize("model", list(BOUNDS))
def test_a_spec_gloss_twin_renders_as_the_khronos_sample_viewer_draws_it(make_renderer, model):
    ref = sv.references()[model]
    path = sv.twin_path(shared_asset(model).parent, model)
    theirs = np.asarray(Image.open(sv.GOLDEN / ref["image"]).convert("RGB"))
    r = make_renderer((320, 240))
    ours, covered = sv.render_like(r, path, ref, "sample-viewer")
    c = sv.compare(ours, theirs, covered)
    if not c["mean"] <= BOUNDS[model]:
        save_failure(f"sample_viewer_{model}", ours=ours, theirs=theirs, diff=diff_image(ours, theirs))
    assert c["pixels"] > 5000 and c["mean"] <= BOUNDS[model], c


def test_the_extensions_diffuse_is_darker_by_its_one_minus_max_specular(make_renderer):
    """Box: diffuse (0.8, 0, 0), specular 0.2. The extension's c_diff takes 20 % off the red diffuse:
    the red channel drops from the Sample Viewer's 230 to what PBR Neutral gives for that (about 214)."""
    ref = sv.references()["Box"]
    path = sv.twin_path(shared_asset("Box").parent, "Box")
    r = make_renderer((320, 240))
    ext, covered = sv.render_like(r, path, ref, "extension")
    whole, _ = sv.render_like(r, path, ref, "sample-viewer")
    inside = covered & (np.abs(whole.astype(int) - 64).max(axis=-1) > 0)
    red_ext, red_whole = np.median(ext[..., 0][inside]), np.median(whole[..., 0][inside])
    assert red_whole == 230 and 205 <= red_ext <= 220, (red_whole, red_ext)
    assert np.array_equal(ext[..., 1][inside], whole[..., 1][inside])  # green: no diffuse, the specular alone


# Transmission: a glass sphere (radius 1, 4 units from the camera) before an emitting backdrop,
# viewer.bench.transmission.sample_viewer_file, against the Sample Viewer's renders of the same
# files (tests/golden/khronos/tr_*.png, looked at). Mean and p99 /255 over the sphere's disc;
# measured 6.5-9.3 and 26-33, the backdrop alone 4.4 and 8 (its emissive texture filtered apart).
# The largest differences are at the rim, where the two Fresnel terms of a grazing view differ.
TRANSMISSION_BOUNDS = {"mean": 12.0, "p99": 40.0}


@pytest.mark.parametrize("case", ["thin", "volume", "attenuated", "rough"])
def test_transmission_renders_as_the_khronos_sample_viewer_draws_it(make_renderer, tmp_path, case):
    import json

    from viewer.bench.transmission import sample_viewer_file

    ref = json.loads((sv.GOLDEN / "transmission.json").read_text())["models"][case]
    path = tmp_path / f"{case}.gltf"
    sample_viewer_file(case, path)
    theirs = np.asarray(Image.open(sv.GOLDEN / ref["image"]).convert("RGB")).astype(int)
    r = make_renderer((320, 240))
    ours, _ = sv.render_like(r, path, ref)
    h, w = theirs.shape[:2]
    yy, xx = np.mgrid[:h, :w]
    radius = h / 2 / np.tan(np.radians(22.5)) / np.sqrt(4.0 ** 2 - 1.0)
    disc = (xx + 0.5 - w / 2) ** 2 + (yy + 0.5 - h / 2) ** 2 < (radius - 2) ** 2
    d = np.abs(ours.astype(int) - theirs).max(axis=-1)[disc]
    if d.mean() > TRANSMISSION_BOUNDS["mean"] or np.percentile(d, 99) > TRANSMISSION_BOUNDS["p99"]:
        save_failure(f"sample_viewer_transmission_{case}", ours=ours, theirs=theirs.astype(np.uint8), diff=diff_image(ours, theirs))
    assert disc.sum() > 10000
    assert d.mean() <= TRANSMISSION_BOUNDS["mean"] and np.percentile(d, 99) <= TRANSMISSION_BOUNDS["p99"], (d.mean(), np.percentile(d, 99))
