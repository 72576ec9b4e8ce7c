"""The AO radius a frame uses, from the settings and the scene's size (no GL): the SSAO passes,
the ray-traced reference and the benches all ask here, so they measure the same thing."""

from __future__ import annotations

import numpy as np

AUTO_RADIUS_FRACTION = 0.04  # of the scene's bounding-box diagonal


def ssao_radius(scene, settings) -> float:
    """R in world units: the setting, or AUTO_RADIUS_FRACTION of the scene's diagonal."""
    if settings.ssao.radius > 0.0:
        return float(settings.ssao.radius)
    lo, hi = scene.bounds()
    return max(float(np.linalg.norm(hi - lo)) * AUTO_RADIUS_FRACTION, 1e-12)
