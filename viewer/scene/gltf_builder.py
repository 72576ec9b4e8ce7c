"""Build small glTF 2.0 files in code: the project's own skinned, morphed, camera and texture
test scenes (CI has no ../shared), each a JSON tree with one embedded buffer.

    b = GltfBuilder()
    pos = b.accessor(positions)                   # float32 VEC3
    mesh = b.mesh([{"attributes": {"POSITION": pos}, "indices": b.indices(faces)}])
    b.node(mesh=mesh, root=True)
    tree = b.tree()                               # json.dumps(tree) is a .gltf file

`skinned_tube()`, `morphed_grid()` and `camera_scene()` are the test scenes.
"""

from __future__ import annotations

import base64
import io
import json
from pathlib import Path

import numpy as np
from PIL import Image

TYPES = {1: "SCALAR", 2: "VEC2", 3: "VEC3", 4: "VEC4", 16: "MAT4"}
DTYPES = {5120: "<i1", 5121: "<u1", 5122: "<i2", 5123: "<u2", 5125: "<u4", 5126: "<f4"}


class GltfBuilder:
    def __init__(self):
        self.blob = bytearray()
        self.t: dict = {"asset": {"version": "2.0", "generator": "viewer.scene.gltf_builder"}, "scene": 0,
                        "scenes": [{"nodes": []}], "nodes": [], "meshes": [], "accessors": [], "bufferViews": []}

    def _list(self, key: str) -> list:
        return self.t.setdefault(key, [])

    def view(self, data: bytes) -> int:
        self.blob += b"\0" * (-len(self.blob) % 4)
        self._list("bufferViews").append({"buffer": 0, "byteOffset": len(self.blob), "byteLength": len(data)})
        self.blob += data
        return len(self.t["bufferViews"]) - 1

    def accessor(self, values, component: int = 5126, normalized: bool = False, kind: str | None = None,
                 sparse: tuple | None = None) -> int:
        """An accessor over `values` ((N,) or (N, C)); `sparse` = (indices, values) replaces rows."""
        a = np.asarray(values)
        a = a.reshape(len(a), -1)
        acc = {"bufferView": self.view(np.ascontiguousarray(a, dtype=DTYPES[component]).tobytes()), "componentType": component,
               "count": len(a), "type": kind or TYPES[a.shape[1]]}
        if normalized:
            acc["normalized"] = True
        if component == 5126 and acc["type"] in ("SCALAR", "VEC2", "VEC3", "VEC4"):
            acc["min"], acc["max"] = [float(v) for v in a.min(axis=0)], [float(v) for v in a.max(axis=0)]
        if sparse is not None:
            rows, vals = np.asarray(sparse[0]), np.asarray(sparse[1]).reshape(len(sparse[0]), -1)
            acc["sparse"] = {"count": len(rows),
                             "indices": {"bufferView": self.view(rows.astype("<u2").tobytes()), "componentType": 5123},
                             "values": {"bufferView": self.view(np.ascontiguousarray(vals, dtype=DTYPES[component]).tobytes())}}
        self._list("accessors").append(acc)
        return len(self.t["accessors"]) - 1

    def indices(self, faces) -> int:
        return self.accessor(np.asarray(faces).reshape(-1), 5125)

    def mesh(self, primitives: list[dict], weights=None, name: str = "") -> int:
        m = {"primitives": primitives, "name": name or f"mesh {len(self.t['meshes'])}"}
        if weights is not None:
            m["weights"] = [float(w) for w in weights]
        self.t["meshes"].append(m)
        return len(self.t["meshes"]) - 1

    def shape(self, part, material: int) -> int:
        """A root node with a mesh of one primitive: a viewer.scene.shapes part (positions,
        normals, UVs, triangles) drawn with `material`."""
        p, n, uv, f = part
        return self.node(root=True, mesh=self.mesh([{
            "attributes": {"POSITION": self.accessor(p), "NORMAL": self.accessor(n), "TEXCOORD_0": self.accessor(uv)},
            "indices": self.indices(f), "material": material}]))

    def node(self, root: bool = False, children=(), **fields) -> int:
        n = {k: v for k, v in fields.items() if v is not None}
        if children:
            n["children"] = list(children)
        self.t["nodes"].append(n)
        index = len(self.t["nodes"]) - 1
        if root:
            self.t["scenes"][0]["nodes"].append(index)
        return index

    def material(self, **fields) -> int:
        self._list("materials").append(fields)
        return len(self.t["materials"]) - 1

    def texture(self, pixels: np.ndarray, sampler: dict | None = None) -> int:
        """A texture over an RGBA8 image (row 0 = top) with an optional sampler."""
        buf = io.BytesIO()
        Image.fromarray(np.asarray(pixels, np.uint8)).save(buf, "PNG")
        self._list("images").append({"bufferView": self.view(buf.getvalue()), "mimeType": "image/png"})
        tex = {"source": len(self.t["images"]) - 1}
        if sampler is not None:
            self._list("samplers").append(sampler)
            tex["sampler"] = len(self.t["samplers"]) - 1
        self._list("textures").append(tex)
        return len(self.t["textures"]) - 1

    def skin(self, joints: list[int], inverse_binds: np.ndarray | None) -> int:
        s = {"joints": list(joints)}
        if inverse_binds is not None:
            s["inverseBindMatrices"] = self.accessor(np.asarray(inverse_binds).transpose(0, 2, 1).reshape(len(joints), 16),
                                                     kind="MAT4")
        self._list("skins").append(s)
        return len(self.t["skins"]) - 1

    def camera(self, **fields) -> int:
        self._list("cameras").append(fields)
        return len(self.t["cameras"]) - 1

    def animate(self, node: int, path: str, times, values, interpolation: str = "LINEAR") -> None:
        """One channel of the file's first animation."""
        anims = self._list("animations")
        if not anims:
            anims.append({"name": "animation", "channels": [], "samplers": []})
        a = anims[0]
        a["samplers"].append({"input": self.accessor(np.asarray(times, float)),
                              "output": self.accessor(np.asarray(values, float).reshape(len(times) * (3 if interpolation == "CUBICSPLINE" else 1), -1)
                                                      if path != "weights" else np.asarray(values, float).reshape(-1)),
                              "interpolation": interpolation})
        a["channels"].append({"sampler": len(a["samplers"]) - 1, "target": {"node": node, "path": path}})

    def tree(self) -> dict:
        t = json.loads(json.dumps(self.t))
        t["buffers"] = [{"byteLength": len(self.blob),
                         "uri": "data:application/octet-stream;base64," + base64.b64encode(bytes(self.blob)).decode()}]
        return t

    def write(self, path) -> Path:
        path = Path(path)
        path.write_text(json.dumps(self.tree()))
        return path


# ---- test scenes ---------------------------------------------------------------------------


def _tube(segments: int = 12, rings: int = 16, radius: float = 0.15, length: float = 2.0):
    """A closed-ish tube along +Y: (positions, normals, faces, height of each vertex in [0, 1])."""
    a = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    ys = np.linspace(0.0, length, rings)
    pos = np.array([[radius * np.cos(t), y, radius * np.sin(t)] for y in ys for t in a])
    nrm = np.array([[np.cos(t), 0.0, np.sin(t)] for _ in ys for t in a])
    faces = []
    for r in range(rings - 1):
        for s in range(segments):
            i0, i1 = r * segments + s, r * segments + (s + 1) % segments
            j0, j1 = i0 + segments, i1 + segments
            faces += [(i0, j0, i1), (i1, j0, j1)]
    return pos, nrm, np.array(faces), np.repeat(ys / length, segments)


def skinned_tube(two_sets: bool = False, inverse_binds: bool = True, joints: int = 3, segments: int = 12,
                 rings: int = 16, scaled_joints: bool = False) -> dict:
    """A tube 2 long skinned to a chain of `joints` joints up its axis that bends over 2 s; each
    vertex is weighted between the two joints nearest its height. With `two_sets` (3 joints)
    the weights are spread over JOINTS_0/WEIGHTS_0 and JOINTS_1/WEIGHTS_1. With `scaled_joints`
    the inner joints also swell and thin unevenly as they bend (joint matrices with scale, as
    rigs exported with stretch have), so that blended matrices differ in size from vertex to vertex."""
    b = GltfBuilder()
    pos, nrm, faces, h = _tube(segments, rings)
    heights = np.linspace(0.0, 1.0, joints)  # joint k sits at height heights[k] (fraction of the length)
    f = h * (joints - 1)
    lo = np.minimum(np.floor(f).astype(int), joints - 2)
    frac = f - lo
    w = np.zeros((len(pos), joints))
    w[np.arange(len(pos)), lo] = 1.0 - frac
    w[np.arange(len(pos)), lo + 1] += frac
    attrs = {"POSITION": b.accessor(pos), "NORMAL": b.accessor(nrm)}
    if two_sets and joints == 3:  # the same influences, split: joint 0 in set 0, joints 1 and 2 in set 1
        zero = 0 * h
        j0, w0 = np.tile([0, 0, 0, 0], (len(pos), 1)), np.stack([w[:, 0], zero, zero, zero], axis=1)
        j1, w1 = np.tile([1, 2, 0, 0], (len(pos), 1)), np.stack([w[:, 1], w[:, 2], zero, zero], axis=1)
        attrs.update(JOINTS_0=b.accessor(j0, 5121), WEIGHTS_0=b.accessor(w0), JOINTS_1=b.accessor(j1, 5123),
                     WEIGHTS_1=b.accessor(w1))
    else:
        j = np.stack([lo, lo + 1, np.zeros_like(lo), np.zeros_like(lo)], axis=1)
        wt = np.stack([1.0 - frac, frac, 0 * h, 0 * h], axis=1)
        attrs.update(JOINTS_0=b.accessor(j, 5121 if joints < 256 else 5123), WEIGHTS_0=b.accessor(wt))
    mat = b.material(pbrMetallicRoughness={"baseColorFactor": [0.8, 0.5, 0.3, 1.0], "metallicFactor": 0.0,
                                           "roughnessFactor": 0.6})
    mesh = b.mesh([{"attributes": attrs, "indices": b.indices(faces), "material": mat}], name="tube")
    length = 2.0
    chain = []
    for k in reversed(range(joints)):  # children first, so that each node can name its child
        step = 0.0 if k == 0 else (heights[k] - heights[k - 1]) * length
        chain.insert(0, b.node(name=f"joint {k}", translation=[0.0, step, 0.0], children=chain[:1]))
    rest = np.tile(np.eye(4), (joints, 1, 1))
    rest[:, 1, 3] = -heights * length  # the inverse of each joint's bind-pose world translation
    skin = b.skin(chain, rest if inverse_binds else None)
    # The mesh node sits somewhere else: the spec says its transform is ignored for skinning.
    b.node(root=True, mesh=mesh, skin=skin, name="skinned", translation=[5.0, 0.0, 0.0])
    b.node(root=True, name="armature", translation=[0.0, -1.0, 0.0], children=[chain[0]])
    bend = np.radians(100.0) / max(joints - 2, 1)  # spread over the inner joints
    for k in range(1, joints - 1):
        quats = [[0.0, 0.0, np.sin(a / 2), np.cos(a / 2)] for a in (0.0, bend, -0.6 * bend)]
        b.animate(chain[k], "rotation", [0.0, 1.0, 2.0], quats)
        if scaled_joints:
            b.animate(chain[k], "scale", [0.0, 1.0, 2.0], [[1.0, 1.0, 1.0], [2.2, 0.5, 0.7], [0.5, 1.6, 1.8]])
    b.animate(chain[0], "rotation", [0.0, 2.0], [[0, 0, 0, 1], [np.sin(0.2), 0, 0, np.cos(0.2)]])
    return b.tree()


def morphed_grid(normals: bool = True, animated: bool = True) -> dict:
    """A 9 x 9 grid with two morph targets (a bump up and a tilt), mesh default weights, and
    (`animated`) a weights channel; without `normals` it has no NORMAL (flat shading)."""
    b = GltfBuilder()
    n = 9
    xs = np.linspace(-1.0, 1.0, n)
    pos = np.array([[x, 0.0, z] for z in xs for x in xs])
    faces = []
    for r in range(n - 1):
        for c in range(n - 1):
            i = r * n + c
            faces += [(i, i + n, i + 1), (i + 1, i + n, i + n + 1)]
    bump = np.zeros_like(pos)
    bump[:, 1] = 0.6 * np.exp(-4.0 * (pos[:, 0] ** 2 + pos[:, 2] ** 2))
    tilt = np.zeros_like(pos)
    tilt[:, 1] = 0.3 * pos[:, 0]
    attrs = {"POSITION": b.accessor(pos)}
    targets = [{"POSITION": b.accessor(bump)}, {"POSITION": b.accessor(tilt)}]
    if normals:
        attrs["NORMAL"] = b.accessor(np.tile([0.0, 1.0, 0.0], (len(pos), 1)))
        # Analytic normal deltas of the two height fields (unnormalised, as the spec allows).
        gb = -8.0 * pos * bump[:, 1:2]
        targets[0]["NORMAL"] = b.accessor(np.stack([-gb[:, 0], 0 * gb[:, 0], -gb[:, 2]], axis=1))
        targets[1]["NORMAL"] = b.accessor(np.tile([-0.3, 0.0, 0.0], (len(pos), 1)))
    mat = b.material(pbrMetallicRoughness={"baseColorFactor": [0.4, 0.7, 0.9, 1.0], "metallicFactor": 0.0},
                     doubleSided=True)
    mesh = b.mesh([{"attributes": attrs, "indices": b.indices(faces), "material": mat, "targets": targets}],
                  weights=[0.5, 0.0], name="grid")
    node = b.node(root=True, mesh=mesh, name="grid")
    if animated:
        b.animate(node, "weights", [0.0, 1.0, 2.0], [[0.0, 0.0], [1.0, 0.5], [0.2, 1.0]])
    return b.tree()


def camera_scene(camera: dict) -> dict:
    """Three boxes on a floor and one file camera (a glTF camera object) looking at them."""
    b = GltfBuilder()
    corners = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    pos, nrm, faces = [], [], []
    for q in quads:
        c = corners[list(q)]
        normal = np.cross(c[1] - c[0], c[2] - c[0])
        normal /= np.linalg.norm(normal)
        base = len(pos)
        pos += list(c)
        nrm += [normal] * 4
        faces += [(base, base + 1, base + 2), (base, base + 2, base + 3)]
    box = b.mesh([{"attributes": {"POSITION": b.accessor(np.array(pos)), "NORMAL": b.accessor(np.array(nrm))},
                   "indices": b.indices(faces),
                   "material": b.material(pbrMetallicRoughness={"baseColorFactor": [0.7, 0.7, 0.7, 1], "metallicFactor": 0.0})}])
    for t, s in (([0.0, -0.55, 0.0], [6.0, 0.1, 6.0]), ([-1.0, 0.0, 0.0], [1, 1, 1]), ([0.8, 0.25, -0.6], [1, 1.5, 1]),
                 ([0.3, -0.2, 1.0], [0.6, 0.6, 0.6])):
        b.node(root=True, mesh=box, translation=t, scale=s)
    cam = b.camera(**camera)
    # Looking down at the boxes from the front right: a -30 degree pitch and a 30 degree yaw.
    yaw, pitch = np.radians(30.0), np.radians(-30.0)
    q_yaw = np.array([0.0, np.sin(yaw / 2), 0.0, np.cos(yaw / 2)])
    q_pitch = np.array([np.sin(pitch / 2), 0.0, 0.0, np.cos(pitch / 2)])
    x1, y1, z1, w1 = q_yaw
    x2, y2, z2, w2 = q_pitch
    q = [w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2, w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
         w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2, w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2]
    b.node(root=True, camera=cam, translation=[2.5, 2.4, 4.3], rotation=[float(v) for v in q], name="view")
    return b.tree()
