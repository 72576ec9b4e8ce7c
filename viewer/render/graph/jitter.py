"""Sub-pixel sample positions shared by still-frame refinement and temporal AA.

A Halton (2, 3) sequence: low-discrepancy, so that the first N offsets of any N cover the pixel
about evenly and N still frames averaged are N x supersampling of the pixel's box (an ordered
grid only converges at square counts). Frame k's offset is the k+1-th point (the 0th, (0, 0), is
the pixel's corner and would repeat at k = 0 and every power of both bases), centred on the pixel.
"""

from __future__ import annotations


def radical_inverse(index: int, base: int) -> float:
    """The index's digits in `base` mirrored about the point: 1 -> 1/b, 2 -> 2/b, b -> 1/b^2, ..."""
    result, scale = 0.0, 1.0 / base
    while index > 0:
        index, digit = divmod(index, base)
        result += digit * scale
        scale /= base
    return result


def halton_jitter(index: int) -> tuple[float, float]:
    """Sample `index`'s offset from the pixel centre, pixels, each coordinate in (-0.5, 0.5)."""
    k = int(index) + 1
    return radical_inverse(k, 2) - 0.5, radical_inverse(k, 3) - 0.5
