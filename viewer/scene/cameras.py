"""Cameras a glTF file carries: perspective (with or without zfar) and orthographic.

A camera is a node's: it looks down the node's -Z with +Y up, from the node's world position,
and follows the node's animation. The loader checks every camera and repairs what has one
obvious meaning (a perspective znear of 0 or less, an aspect ratio of 0) with one warning line;
a camera degenerate otherwise is skipped with one warning. The picture keeps its own aspect ratio
(`aspectRatio` would stretch it), and the camera's shot is kept whole in it: Scene.file_camera
widens the view where the picture is narrower than the shot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from viewer.scene.gltf_checks import Broken, finite, short
from viewer.scene.gltf_json import GltfDocument
from viewer.scene.model import Camera

REPAIRED_ZNEAR_FRACTION = 1e-3  # of zfar (or of 1000 units without one) for a znear <= 0


@dataclass(frozen=True)
class FileCamera:
    index: int  # into the file's cameras
    node: int  # the node that places it
    name: str
    projection: str  # "perspective" or "orthographic"
    fov_y: float  # degrees (perspective)
    ortho_height: float  # ymag (orthographic)
    near: float
    far: float  # inf: a perspective camera without zfar
    aspect: float | None = None  # the shot's width / height (aspectRatio, or xmag / ymag); None: the image's

    def at(self, world: np.ndarray, focus: float = 1.0) -> Camera:
        """The camera placed by its node's world matrix; `focus` is how far ahead the target (the
        orbit pivot of the window) lies."""
        m = np.asarray(world, dtype=np.float64)
        position = m[:3, 3]
        forward = _unit(-m[:3, 2], (0.0, 0.0, -1.0))
        up = _unit(m[:3, 1], (0.0, 1.0, 0.0))
        target = position + forward * max(float(focus), 1e-9)
        return Camera(tuple(position), tuple(target), tuple(up), self.fov_y, self.near, self.far, self.projection,
                      self.ortho_height, self.name)

    def describe(self) -> str:
        far = "infinite" if math.isinf(self.far) else f"{self.far:g}"
        if self.projection == "orthographic":
            return f"orthographic, ymag {self.ortho_height:g}, znear {self.near:g}, zfar {far}"
        return f"perspective, yfov {self.fov_y:.4g} deg, znear {self.near:g}, zfar {far}"


def _unit(v: np.ndarray, fallback) -> np.ndarray:
    n = float(np.linalg.norm(v))
    return v / n if n > 0 and np.isfinite(n) else np.asarray(fallback, dtype=np.float64)


def _number(where: str, value, default=None) -> float | None:
    if value is None:
        return default
    f = finite(value)
    if f is None:
        raise Broken(where, f"{short(value)} is not a finite number")
    return f


def camera_params(doc: GltfDocument, index: int, warnings: list[str]) -> dict:
    """The checked (and where obvious, repaired) projection of cameras[index]."""
    c = doc.checks.item("cameras", index)
    where = f"/cameras/{index}"
    kind = c.get("type")
    if kind not in ("perspective", "orthographic"):
        raise Broken(f"{where}/type", f"{kind!r} is not perspective or orthographic")
    p = c.get(kind)
    if not isinstance(p, dict):
        raise Broken(where, f"has type {kind} but no '{kind}' object")
    near = _number(f"{where}/{kind}/znear", p.get("znear"))
    far = _number(f"{where}/{kind}/zfar", p.get("zfar"))
    if kind == "perspective":
        yfov = _number(f"{where}/perspective/yfov", p.get("yfov"))
        if yfov is None or not 0.0 < yfov < math.pi:
            raise Broken(f"{where}/perspective/yfov", f"{yfov!r} is not between 0 and pi radians")
        aspect = _number(f"{where}/perspective/aspectRatio", p.get("aspectRatio"))
        if aspect is not None and aspect <= 0.0:
            warnings.append(f"{where}/perspective/aspectRatio is {aspect:g}: ignored (the image's aspect ratio is used)")
            aspect = None
        if near is None or near <= 0.0:
            repaired = (far if far is not None and far > 0 else 1000.0) * REPAIRED_ZNEAR_FRACTION
            warnings.append(f"{where}/perspective/znear is {near!r}, not above 0: {repaired:g} is used")
            near = repaired
        if far is not None and far <= near:
            raise Broken(f"{where}/perspective", f"zfar {far:g} is not beyond znear {near:g}")
        return {"projection": kind, "fov_y": math.degrees(yfov), "ortho_height": 1.0, "near": near,
                "far": math.inf if far is None else far, "aspect": aspect}
    xmag = _number(f"{where}/orthographic/xmag", p.get("xmag"))
    ymag = _number(f"{where}/orthographic/ymag", p.get("ymag"))
    if not xmag or not ymag:
        raise Broken(f"{where}/orthographic", f"xmag {xmag!r} and ymag {ymag!r} must both be non-zero")
    if near is None or near < 0.0 or far is None or far <= near:
        raise Broken(f"{where}/orthographic", f"znear {near!r} and zfar {far!r} must satisfy 0 <= znear < zfar")
    return {"projection": kind, "fov_y": 45.0, "ortho_height": abs(ymag), "near": near, "far": far,
            "aspect": abs(xmag / ymag)}


def file_cameras(doc: GltfDocument, nodes: list[int], warnings: list[str]) -> list[FileCamera]:
    """Every camera placed by a node of the scene, ordered by camera index; a broken one is
    skipped with one warning."""
    params: dict[int, dict | Broken] = {}
    out = []
    for node in nodes:
        n = doc.list("nodes")[node]
        if "camera" not in n:
            continue
        try:
            i = doc.checks.node_reference(node, "camera", "cameras")
            if i not in params:
                try:
                    params[i] = camera_params(doc, i, warnings)
                except Broken as exc:
                    params[i] = exc
            if isinstance(params[i], Broken):
                raise params[i]
        except Broken as exc:
            warnings.append(f"/nodes/{node}/camera skipped: {exc}")
            continue
        name = str(doc.list("cameras")[i].get("name", n.get("name", f"camera {i}")))
        out.append(FileCamera(i, node, name, **params[i]))
    return sorted(out, key=lambda c: (c.index, c.node))
