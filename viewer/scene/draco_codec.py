"""KHR_draco_mesh_compression: one primitive's attributes and triangles from its Draco bytes.

The extension names a bufferView holding a Draco mesh and, per glTF attribute, the Draco
attribute's unique id. The primitive's accessors keep only their description (type,
componentType, normalized, count); the values come from the decoded mesh, in its own vertex
order, and so do the indices. Decoding is Google's Draco through DracoPy, imported only when a
file has such a primitive.
"""

from __future__ import annotations

import numpy as np

from viewer.scene.gltf_checks import COMPONENTS, Broken, integer, obj
from viewer.scene.gltf_json import DTYPES, NORMALIZE

EXTENSION = "KHR_draco_mesh_compression"


class DracoPrimitive:
    """The decoded mesh of one primitive: `attribute(name)` as float64 rows, `indices`."""

    def __init__(self, doc, where: str, ext, attributes: dict):
        import time

        try:
            import DracoPy
        except ImportError:  # pragma: no cover - a dependency; only a broken install lacks it
            raise Broken(where, "is Draco-compressed and DracoPy is not installed") from None
        ext = obj(f"{where}/extensions/{EXTENSION}", ext, False)
        self.where = f"{where}/extensions/{EXTENSION}"
        view = doc.checks.index(f"{self.where}/bufferView", ext.get("bufferView"), "bufferViews")
        self.ids = obj(f"{self.where}/attributes", ext.get("attributes"), False)
        for name, uid in self.ids.items():
            integer(f"{self.where}/attributes/{name}", uid)
        self.doc, self.accessors = doc, attributes
        data = doc.view_bytes(view)
        t0 = time.perf_counter()
        try:
            self.mesh = DracoPy.decode(bytes(data))
        except Exception as exc:  # DracoPy raises its own kinds (and ValueError) for bad data
            raise Broken(f"/bufferViews/{view}", f"is not a Draco mesh ({exc.__class__.__name__})") from None
        finally:
            doc.timed("draco", time.perf_counter() - t0)
        faces = getattr(self.mesh, "faces", None)
        if faces is None or len(faces) == 0:
            raise Broken(f"/bufferViews/{view}", "is a Draco point cloud, not a mesh")
        self.indices = np.asarray(faces, dtype=np.int64).reshape(-1)

    def has(self, name: str) -> bool:
        return name in self.ids

    def attribute(self, name: str) -> np.ndarray:
        """(count, components) float64 of a compressed attribute, interpreted as its accessor
        describes it (normalised integers scaled to [0, 1] or [-1, 1])."""
        where = f"{self.where}/attributes/{name}"
        found = self.mesh.get_attribute_by_unique_id(int(self.ids[name]))
        if found is None:
            raise Broken(where, f"Draco attribute {self.ids[name]} is not in the mesh")
        values = np.asarray(found["data"])
        a = self.doc.checks.accessor(self.accessors[name])
        comps = COMPONENTS[a["type"]]
        values = values.reshape(len(values), -1)
        if values.shape != (a["count"], comps):
            raise Broken(where, f"decodes to {values.shape[0]} x {values.shape[1]} values, its accessor says "
                         f"{a['count']} x {comps}")
        if a.get("normalized") and a["componentType"] in NORMALIZE and np.issubdtype(values.dtype, np.integer):
            return np.maximum(values.astype(np.float64) / NORMALIZE[a["componentType"]], -1.0)
        if np.issubdtype(np.dtype(DTYPES[a["componentType"]]), np.integer) and not np.issubdtype(values.dtype, np.integer):
            values = np.round(values)  # an integer attribute (joints) decoded as float
        return values.astype(np.float64)
