"""The display transform on the GPU (shaders/tonemap.frag) against its float64 twin
(viewer/reference/tonemap.py), for every operator, on a frame with darks, mid-tones and
highlights; and Khronos PBR Neutral's defining property, checked on the CPU side alone."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import scene
from viewer.reference.tonemap import display, neutral
from viewer.render.settings import without_filters


@pytest.mark.parametrize("operator", ["aces", "reinhard", "none", "neutral"])
def test_the_gpu_tone_curve_is_the_references(make_renderer, operator):
    sc = scene("demo:materials")
    s = without_filters()
    s.render.tonemap = operator
    s.render.exposure = 2.0  # pushes the key light's highlights into every curve's rolloff
    frame = make_renderer((160, 90)).render(sc, sc.default_camera(160 / 90), s)
    want = display(frame.target("hdr")[..., :3].astype(np.float64), s.render.exposure, operator) * 255.0
    got = frame.image()[..., :3].astype(np.float64)
    assert np.abs(got - want).max() <= 1.0
    assert want.max() - want.min() > 150  # the frame spans the curve


def test_neutral_keeps_a_base_colour_under_unit_light_and_rolls_off_above():
    """PBR Neutral's specification: below 0.76 a colour whose smallest channel is at least 0.08
    only loses the 0.04 offset; above, the peak maps monotonically into (0.76, 1)."""
    c = np.array([[0.5, 0.3, 0.1], [0.7, 0.7, 0.7]])
    assert np.allclose(neutral(c), c - 0.04)
    peaks = np.linspace(0.9, 50.0, 200)
    out = neutral(np.stack([peaks, 0.5 * peaks, 0.2 * peaks], axis=-1)).max(axis=-1)
    assert np.all(np.diff(out) > 0) and out[0] > 0.76 and out[-1] < 1.0
