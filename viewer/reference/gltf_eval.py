"""A glTF file's geometry at time t, evaluated on the CPU in float64 straight from the spec.

The oracle for skins, morph targets and node animation. It shares nothing with the renderer's
path beyond decoding accessor bytes (viewer.scene.gltf_json, which undoes meshopt compression, and
viewer.scene.draco_codec for Draco primitives): it has its own animation sampling
(scipy's Slerp for rotations), node hierarchy, morphing and linear blend skinning, and it
produces world-space triangles that viewer.reference.raycast casts rays against.

Where the spec leaves a file invalid, it does what the loader's repairs promise: joint
weights are renormalised to sum to 1 (indices beyond the skin lose their weight), a skin
without inverse bind matrices uses identities, a perspective znear <= 0 is not its business.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation, Slerp

from viewer.reference.raycast import WorldMesh
from viewer.scene.draco_codec import EXTENSION as DRACO, DracoPrimitive
from viewer.scene.gltf_json import GltfDocument


@dataclass
class EvaluatedPrimitive:
    positions: np.ndarray  # (N, 3) world
    normals: np.ndarray | None  # (N, 3) world unit normals; None: flat (face normals)
    faces: np.ndarray  # (F, 3) corners, wound front-facing counter-clockwise
    double_sided: bool
    blended: bool  # alpha BLEND: not in the G-buffer


def _sample(times: np.ndarray, values: np.ndarray, interp: str, t: float, rotation: bool) -> np.ndarray:
    """glTF animation sampler at t (Appendix C): clamped at both ends."""
    k = len(times)
    if interp == "CUBICSPLINE":
        v = values.reshape(k, 3, -1)
        if t <= times[0] or k == 1:
            out = v[0, 1]
        elif t >= times[-1]:
            out = v[-1, 1]
        else:
            i = int(np.searchsorted(times, t, side="right") - 1)
            td = times[i + 1] - times[i]
            s = (t - times[i]) / td
            out = ((2 * s**3 - 3 * s**2 + 1) * v[i, 1] + td * (s**3 - 2 * s**2 + s) * v[i, 2]
                   + (-2 * s**3 + 3 * s**2) * v[i + 1, 1] + td * (s**3 - s**2) * v[i + 1, 0])
        return out / np.linalg.norm(out) if rotation else out
    values = values.reshape(k, -1)
    if t <= times[0] or k == 1:
        return values[0]
    if t >= times[-1]:
        return values[-1]
    i = int(np.searchsorted(times, t, side="right") - 1)
    if interp == "STEP":
        return values[i]
    if rotation:  # shortest-path spherical interpolation between the two keys
        a, b = values[i], values[i + 1]
        if np.dot(a, b) < 0:
            b = -b
        return Slerp([times[i], times[i + 1]], Rotation.from_quat([a, b]))([t]).as_quat()[0]
    s = (t - times[i]) / (times[i + 1] - times[i])
    return values[i] * (1 - s) + values[i + 1] * s


def _trs(t, r, s) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = Rotation.from_quat(r).as_matrix() * np.asarray(s, float)[None, :]
    m[:3, 3] = t
    return m


class GltfEvaluation:
    def __init__(self, path: str | Path):
        self.doc = GltfDocument(Path(path))
        self.tree = self.doc.tree

    def _animated(self, t: float) -> dict[tuple[int, str], np.ndarray]:
        anims = self.tree.get("animations", [])
        if not anims:
            return {}
        a = anims[0]
        out = {}
        for c in a.get("channels", []):
            target = c["target"]
            if "node" not in target:
                continue
            s = a["samplers"][c["sampler"]]
            times = self.doc.accessor(s["input"])[:, 0]
            values = self.doc.accessor(s["output"])
            out[(target["node"], target["path"])] = _sample(times, values, s.get("interpolation", "LINEAR"), t,
                                                            target["path"] == "rotation")
        return out

    def world_matrices(self, t: float) -> list[np.ndarray]:
        nodes = self.tree.get("nodes", [])
        anim = self._animated(t)
        parent = {c: i for i, n in enumerate(nodes) for c in n.get("children", [])}
        local = []
        for i, n in enumerate(nodes):
            if "matrix" in n and not any((i, p) in anim for p in ("translation", "rotation", "scale")):
                local.append(np.asarray(n["matrix"], float).reshape(4, 4).T)
                continue
            if "matrix" in n:  # animated: the matrix is its rest TRS
                m = np.asarray(n["matrix"], float).reshape(4, 4).T
                sc = np.linalg.norm(m[:3, :3], axis=0)
                rest = (m[:3, 3], Rotation.from_matrix(m[:3, :3] / sc).as_quat(), sc)
            else:
                rest = (n.get("translation", (0, 0, 0)), n.get("rotation", (0, 0, 0, 1)), n.get("scale", (1, 1, 1)))
            trs = [anim.get((i, p), rest[k]) for k, p in enumerate(("translation", "rotation", "scale"))]
            local.append(_trs(*trs))
        world: dict[int, np.ndarray] = {}

        def resolve(i):
            if i not in world:
                world[i] = (resolve(parent[i]) if i in parent else np.eye(4)) @ local[i]
            return world[i]

        return [resolve(i) for i in range(len(nodes))]

    def primitives(self, t: float) -> list[EvaluatedPrimitive]:
        """Every triangle primitive of the file's scene at time t, in world space."""
        nodes = self.tree.get("nodes", [])
        world = self.world_matrices(t)
        anim = self._animated(t)
        scenes = self.tree.get("scenes", [])
        roots = scenes[self.tree.get("scene", 0)]["nodes"] if scenes else [i for i in range(len(nodes))
                                                                            if not any(i in n.get("children", []) for n in nodes)]
        order, stack = [], list(roots)
        while stack:
            i = stack.pop()
            order.append(i)
            stack.extend(nodes[i].get("children", []))
        out = []
        for i in order:
            n = nodes[i]
            if "mesh" not in n:
                continue
            mesh = self.tree["meshes"][n["mesh"]]
            for p in mesh["primitives"]:
                prim = self._primitive(p, mesh, n, i, world, anim)
                if prim is not None:
                    out.append(prim)
        return out

    def _primitive(self, p, mesh, n, node, world, anim) -> EvaluatedPrimitive | None:
        acc = self.doc.accessor
        mode = p.get("mode", 4)
        if mode not in (4, 5, 6):
            return None
        draco = (p.get("extensions") or {}).get(DRACO)
        if draco is not None:  # compressed: the values (and indices) come out of the Draco bytes
            decoded = DracoPrimitive(self.doc, "", draco, p["attributes"])
            attribute = decoded.attribute
        else:
            attribute = lambda name: acc(p["attributes"][name])  # noqa: E731
        pos = attribute("POSITION")
        nor = attribute("NORMAL") if "NORMAL" in p["attributes"] else None
        if draco is not None:
            idx = decoded.indices
        else:
            idx = acc(p["indices"])[:, 0].astype(np.int64) if "indices" in p else np.arange(len(pos))
        if mode == 4:
            faces = idx[: len(idx) // 3 * 3].reshape(-1, 3)
        elif mode == 5:
            faces = np.array([(idx[k], idx[k + 1], idx[k + 2]) if k % 2 == 0 else (idx[k + 1], idx[k], idx[k + 2])
                              for k in range(len(idx) - 2)], dtype=np.int64).reshape(-1, 3)
        else:
            faces = np.array([(idx[0], idx[k + 1], idx[k + 2]) for k in range(len(idx) - 2)], dtype=np.int64).reshape(-1, 3)
        targets = p.get("targets", [])
        if targets:
            count = len(targets)
            w = anim.get((node, "weights"))
            if w is None:
                w = n.get("weights", mesh.get("weights", [0.0] * count))
            w = np.asarray(w, float).reshape(-1)[:count]
            for k, target in enumerate(targets):
                if "POSITION" in target:
                    pos = pos + w[k] * acc(target["POSITION"])
                if "NORMAL" in target and nor is not None:
                    nor = nor + w[k] * acc(target["NORMAL"])
        skinned = "skin" in n and "JOINTS_0" in p["attributes"] and "WEIGHTS_0" in p["attributes"]
        if skinned:
            skin = self.tree["skins"][n["skin"]]
            joints = skin["joints"]
            ibm = (acc(skin["inverseBindMatrices"]).reshape(-1, 4, 4).transpose(0, 2, 1)
                   if "inverseBindMatrices" in skin else np.tile(np.eye(4), (len(joints), 1, 1)))
            palette = np.array([world[j] for j in joints]) @ ibm[: len(joints)]
            js = [attribute(f"JOINTS_{s}") for s in (0, 1) if f"JOINTS_{s}" in p["attributes"]]
            ws = [attribute(f"WEIGHTS_{s}") for s in (0, 1) if f"WEIGHTS_{s}" in p["attributes"]]
            j = np.concatenate(js[: len(ws)], axis=1).astype(np.int64)
            wt = np.concatenate(ws[: len(js)], axis=1)
            valid = (j >= 0) & (j < len(joints))
            wt = np.where(valid, np.maximum(wt, 0.0), 0.0)
            j = np.where(valid, j, 0)
            total = wt.sum(axis=1, keepdims=True)
            wt = np.where(total > 0, wt / np.where(total > 0, total, 1.0), np.eye(1, wt.shape[1]))
            m = np.einsum("vk,vkij->vij", wt, palette[j])  # per vertex: sum_k w_k J_k
            world_pos = np.einsum("vij,vj->vi", m[:, :3, :3], pos) + m[:, :3, 3]
            world_nor = None
            if nor is not None:
                world_nor = np.einsum("vij,vj->vi", np.linalg.inv(m[:, :3, :3]).transpose(0, 2, 1), nor)
        else:
            m = world[node]
            world_pos = pos @ m[:3, :3].T + m[:3, 3]
            world_nor = nor @ np.linalg.inv(m[:3, :3]) if nor is not None else None  # n^T M^-1 = (M^-T n)^T
            if np.linalg.det(m[:3, :3]) < 0:
                faces = faces[:, ::-1]
        if world_nor is not None:
            world_nor = world_nor / np.linalg.norm(world_nor, axis=1, keepdims=True)
        mat = self.tree.get("materials", [])[p["material"]] if "material" in p else {}
        return EvaluatedPrimitive(world_pos, world_nor, faces, bool(mat.get("doubleSided", False)),
                                  mat.get("alphaMode", "OPAQUE") == "BLEND")

    def world_mesh(self, t: float) -> WorldMesh:
        """The G-buffer surfaces at t as one triangle soup for viewer.reference.raycast."""
        verts, faces, normals, sided = [], [], [], []
        base = 0
        for p in self.primitives(t):
            if p.blended or not len(p.faces):
                continue
            f = p.faces
            if p.normals is None:  # flat: every corner has its triangle's normal
                c = p.positions[f]
                fn = np.cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 0])
                fn /= np.maximum(np.linalg.norm(fn, axis=1, keepdims=True), 1e-300)
                corner = np.repeat(fn[:, None, :], 3, axis=1)
            else:
                corner = p.normals[f]
            verts.append(p.positions)
            faces.append(f + base)
            normals.append(corner)
            sided.append(np.full(len(f), p.double_sided))
            base += len(p.positions)
        mesh = trimesh.Trimesh(np.concatenate(verts), np.concatenate(faces), process=False)
        sided = np.concatenate(sided)
        return WorldMesh(mesh, np.concatenate(normals), sided, np.zeros(len(sided), np.int64))

    def duration(self) -> float:
        anims = self.tree.get("animations", [])
        if not anims:
            return 0.0
        return max(float(self.doc.accessor(s["input"])[:, 0].max()) for s in anims[0]["samplers"])
