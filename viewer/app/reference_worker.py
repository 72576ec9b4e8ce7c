"""The ray-traced AO for the ao_reference / ao_error views, computed off the UI thread.

The reference takes seconds at window size, so it runs in a background thread (Embree releases
the GIL while it traces). Until it is ready for the current camera and size, the views show
what the plan can make without it, and the panel says that it is being computed.
"""

from __future__ import annotations

import threading

import numpy as np

from viewer.render.graph.views import views_needing

INTERACTIVE_SAMPLES = 64


class ReferenceWorker:
    def __init__(self, samples: int = INTERACTIVE_SAMPLES):
        self.samples = samples
        self._key = None
        self._result: np.ndarray | None = None
        self._thread: threading.Thread | None = None
        self.status = ""

    def inputs(self, view: str, scene, camera, size, radius: float) -> dict:
        """{"ao_reference": array} when ready for exactly this view of the scene, else {}."""
        if view not in views_needing("ao_reference"):
            return {}
        key = (id(scene), camera.position, camera.target, camera.fov_y, camera.near, camera.far, camera.projection,
               camera.ortho_height, tuple(camera.shift), tuple(size), radius)
        if key == self._key and self._result is not None:
            self.status = f"reference AO: {self.samples} rays per pixel"
            return {"ao_reference": self._result}
        if self._thread is None or not self._thread.is_alive():
            self._start(key, scene, camera, size, radius)
        self.status = "computing the reference AO (hold the camera still)..."
        return {}

    def _start(self, key, scene, camera, size, radius) -> None:
        from viewer.reference.ao import reference_ao

        self._key, self._result = key, None

        def work():
            ao = reference_ao(scene, camera, size, radius, self.samples, progress=False).ao
            if self._key == key:
                self._result = ao

        self._thread = threading.Thread(target=work, name="reference-ao", daemon=True)
        self._thread.start()

    def wait(self, timeout: float | None = None) -> None:
        if self._thread is not None:
            self._thread.join(timeout)
