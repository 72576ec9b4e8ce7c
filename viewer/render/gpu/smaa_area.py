"""SMAA's area texture, made here in float64: how much of the colour across an edge each pixel
along it takes, given the edge's shape (shaders/smaa.frag, aa.mode = smaa).

An edge runs between two rows of pixels ("p's side", where the shader stands, and "the other
side"). Searching along it finds the distance to each end, `d_a` and `d_b` pixels, and at each
end whether a crossing edge leaves it on p's side, on the other side, both or neither. As in
morphological AA (Reshetov 2009; Jimenez et al., Practical MLAA, 2011; SMAA, 2012), the true
boundary is taken to be the line through the middles of the crossing edges: at an end it is half a
pixel to p's side (-0.5) or to the other side (+0.5), or on the edge (0: no crossing, or both).
- Z shapes (opposite ends): one straight line from end to end;
- U shapes (the same side at both ends): two lines that meet the edge in its middle;
- L shapes (a crossing at one end only): one line from that end to the far end of the edge.
Where the line lies on p's side, p is partly covered by the other side's colour (the first value);
where it lies on the other side, the pixel across is partly covered by p's (the second). Both
are areas under the line within the pixel's span, in [0, 0.5].

A step of a slanted boundary is a crossing edge one pixel long after which the edge goes on one
row (or column) over. An end whose crossing edge goes on beyond the step, or after which no edge
goes on (a straight edge that ends at another object), may be a corner rather than a step, and a
corner should stay sharp; the two are taken as equally likely: such an end (codes 4 and 5) gets
half a step's height (SMAA detects corners for the same reason). The shader tells them apart.

The table is indexed by (crossing code at end a) * (D + 1) + d_a along x and (code at end b) *
(D + 1) + d_b along y, D = MAX_DISTANCE; codes: 0 none, 1 p's side, 2 the other side, 3 both,
4 and 5 as 1 and 2 at a possible corner.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

MAX_DISTANCE = 32  # pixels searched along an edge each way
CORNER_KEEP = 0.5  # of a step's height where the crossing edge goes on: a step or a corner's side, as likely
CODES = 6
# Where the boundary leaves an end, by its crossing code: 0 none, 1 a step on p's side, 2 on the
# other side, 3 both; 4 and 5: as 1 and 2 where the crossing is no clear step (it goes on beyond
# the step, or no edge goes on after it).
SIDE_HEIGHT = {0: 0.0, 1: -0.5, 2: 0.5, 3: 0.0, 4: -0.5 * CORNER_KEEP, 5: 0.5 * CORNER_KEEP}
SAMPLES = 64  # per pixel, for the integration (exact for lines; the U's kink is at a pixel boundary or centre)


def boundary(x: np.ndarray, length: float, h_a: float, h_b: float) -> np.ndarray:
    """The reconstructed boundary's height over the edge, for x in [0, length] from end a."""
    if h_a == 0.0 and h_b == 0.0:
        return np.zeros_like(x)
    if h_a != 0.0 and h_b != 0.0 and np.sign(h_a) == np.sign(h_b):  # U: down to the edge in the middle, back up
        half = length / 2.0
        return np.where(x < half, h_a * (1.0 - x / half), h_b * (x - half) / half)
    return h_a + (h_b - h_a) * x / length  # Z, or L (one of them 0)


def pixel_areas(d_a: int, d_b: int, code_a: int, code_b: int) -> tuple[float, float]:
    """(what p takes of the other side, what the pixel across takes of p) for the pixel d_a from
    end a and d_b from end b."""
    length = d_a + d_b + 1.0
    x = d_a + (np.arange(SAMPLES) + 0.5) / SAMPLES
    h = boundary(x, length, SIDE_HEIGHT[code_a], SIDE_HEIGHT[code_b])
    return float(np.mean(np.maximum(-h, 0.0))), float(np.mean(np.maximum(h, 0.0)))


@lru_cache(maxsize=2)
def area_table(max_distance: int = MAX_DISTANCE) -> np.ndarray:
    """(CODES (D + 1), CODES (D + 1), 2) float32: rows are end b (code, distance), columns end a."""
    n = max_distance + 1
    table = np.zeros((CODES * n, CODES * n, 2), np.float64)
    for code_a in range(CODES):
        for code_b in range(CODES):
            for d_a in range(n):
                for d_b in range(n):
                    table[code_b * n + d_b, code_a * n + d_a] = pixel_areas(d_a, d_b, code_a, code_b)
    return table.astype(np.float32)
