"""Sample positions shared by still-frame refinement and temporal AA: the sub-pixel jitter, and
the R2 points that sampled effects take a new offset from each frame.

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


# The R2 sequence's step (Roberts 2018: 1/g and 1/g^2, g the plastic number's generalisation to 2D).
R2_STEP = (0.7548776662466927, 0.5698402909980532)


def r2_offset(index: int) -> tuple[float, float]:
    """The index-th point of the R2 sequence from (0, 0): evenly spread in [0, 1)^2 for every
    count of points, for effects that draw new samples each frame of a sequence (AO's noise
    shift, the shadow kernel's turn); index 0 is (0, 0), the frame as it is without a sequence."""
    return (float((index * R2_STEP[0]) % 1.0), float((index * R2_STEP[1]) % 1.0))
