"""The G-buffer precision study's findings, which the default layout rests on (docs/gbuffer-precision.md)."""

from __future__ import annotations

import pytest

from viewer.bench import precision


@pytest.fixture(scope="module")
def rows():
    return {r["key"]: r for r in precision.run("demo:atrium", (192, 108), log=lambda *_: None)}


def worst(r):
    return max(r["near"], r["mid"], r["far"], r["far_from_origin"])


def test_linear_view_depth_is_as_precise_as_float32_positions_at_a_quarter_of_the_memory(rows):
    assert rows["vdepth"]["bytes"] * 4 == rows["pos_rel32"]["bytes"]
    assert worst(rows["vdepth"]) <= 2e-6  # |p - p_ref| / depth, everywhere, also 1e5 from the origin
    assert worst(rows["pos_rel16"]) > 100 * worst(rows["vdepth"])


def test_camera_relative_positions_survive_being_far_from_the_origin(rows):
    world = rows["pos_world32"]
    assert world["mid"] <= 2e-6  # at the origin a world-space target is fine...
    assert world["far_from_origin"] > 100 * rows["pos_rel32"]["far_from_origin"]  # ...1e5 away it is not


def test_reversed_float_depth_beats_24_bit_depth(rows):
    assert worst(rows["depth_f32r"]) <= 2e-6
    assert worst(rows["depth_d24"]) > 5 * worst(rows["depth_f32r"])


def test_octahedral_normals_are_the_best_4_byte_encoding(rows):
    assert worst(rows["n_oct"]) <= 0.01  # degrees
    assert rows["n_oct"]["bytes"] == rows["n10"]["bytes"] == 4
    assert worst(rows["n10"]) > 10 * worst(rows["n_oct"])
    assert worst(rows["n16f"]) > worst(rows["n_oct"])  # and RGBA16F costs twice as much
