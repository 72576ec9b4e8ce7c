"""Vertex data that lighting can trust: normals, tangents and repairs of bad input.

`build_mesh` is the single door through which loaders and demo builders create Mesh objects.
It drops zero-area and non-finite triangles, fills in missing normals (area-weighted), replaces
zero-length or NaN normals, and generates tangents from UVs (per-triangle UV derivatives,
accumulated and Gram-Schmidt orthogonalised, the core of MikkTSpace without its welding rules).
Every repair is counted, so that `viewer info` can report it.
"""

from __future__ import annotations

from collections import Counter

import numpy as np

from viewer.scene.model import Mesh

_EPS = 1e-30


def _unit(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Normalised rows and a mask of rows that were too short or not finite to normalise."""
    n = np.linalg.norm(v, axis=1)
    bad = ~np.isfinite(n) | (n < 1e-12)
    out = np.zeros_like(v)
    ok = ~bad
    out[ok] = v[ok] / n[ok, None]
    return out, bad


def face_normals(p: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unnormalised (area-weighted) face normals and twice the triangle areas."""
    cross = np.cross(p[f[:, 1]] - p[f[:, 0]], p[f[:, 2]] - p[f[:, 0]])
    return cross, np.linalg.norm(cross, axis=1)


def vertex_normals(p: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Area-weighted vertex normals (a vertex with no valid face gets +Y)."""
    cross, _ = face_normals(p, f)
    acc = np.zeros_like(p)
    for k in range(3):
        np.add.at(acc, f[:, k], cross)
    n, bad = _unit(acc)
    n[bad] = (0.0, 1.0, 0.0)
    return n


def _any_perpendicular(n: np.ndarray) -> np.ndarray:
    helper = np.where(np.abs(n[:, 0:1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    t, _ = _unit(np.cross(helper, n))
    return t


def vertex_tangents(p: np.ndarray, n: np.ndarray, uv: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, int]:
    """(N, 4) tangents with the bitangent sign in w, and how many needed a fallback."""
    e1 = p[f[:, 1]] - p[f[:, 0]]
    e2 = p[f[:, 2]] - p[f[:, 0]]
    d1 = uv[f[:, 1]] - uv[f[:, 0]]
    d2 = uv[f[:, 2]] - uv[f[:, 0]]
    det = d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1]
    ok = np.abs(det) > 1e-20
    r = np.zeros_like(det)
    r[ok] = 1.0 / det[ok]
    sdir = (e1 * d2[:, 1:2] - e2 * d1[:, 1:2]) * r[:, None]
    tdir = (e2 * d1[:, 0:1] - e1 * d2[:, 0:1]) * r[:, None]
    t_acc = np.zeros_like(p)
    b_acc = np.zeros_like(p)
    for k in range(3):
        np.add.at(t_acc, f[:, k], sdir)
        np.add.at(b_acc, f[:, k], tdir)
    # Gram-Schmidt against the normal.
    t = t_acc - n * np.sum(n * t_acc, axis=1, keepdims=True)
    t, bad = _unit(t)
    if bad.any():
        t[bad] = _any_perpendicular(n[bad])
    w = np.where(np.sum(np.cross(n, t) * b_acc, axis=1) < 0.0, -1.0, 1.0)
    return np.concatenate([t, w[:, None]], axis=1), int(bad.sum())


MAX_COORDINATE = 1e30  # metres; the renderer's float32 reaches 3e38


def _columns(values, rows: int, width: int) -> np.ndarray | None:
    """A per-vertex attribute as (rows, width) float64, or None where it is absent or has another
    shape (treated as missing; an OBJ `vt` may carry a third coordinate, which is dropped)."""
    if values is None:
        return None
    try:
        a = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError):
        return None
    if a.ndim != 2 or a.shape[0] != rows or a.shape[1] < width:
        return None
    return a[:, :width].copy()


def build_mesh(
    name: str,
    positions,
    indices,
    normals=None,
    uvs=None,
    tangents=None,
    material: int = 0,
    repairs: Counter | None = None,
    missing_normals: str = "smooth",
    extras: dict | None = None,
    keep_degenerate: bool = False,
) -> Mesh:
    """Validate and complete vertex data; record what was repaired in `repairs`.

    Missing normals are area-weighted vertex normals ("smooth", right for scanned OBJ meshes)
    or face normals on unwelded vertices ("flat", which glTF 2.0 requires of a loader).
    `extras` are more per-vertex arrays by Mesh field name (uvs1, colors, joints, skin_weights;
    morph_deltas as (N, T, 3, 3)): they follow the vertices wherever these are rebuilt.
    `keep_degenerate` keeps zero-area triangles, which a morph target or skin may open up."""
    repairs = repairs if repairs is not None else Counter()
    p = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    f = np.asarray(indices, dtype=np.int64).reshape(-1, 3)
    nv = len(p)

    # Triangles must index real vertices, have finite corners and non-zero area.
    if len(f):
        in_range = np.all((f >= 0) & (f < nv), axis=1)
        repairs["out-of-range triangles dropped"] += int((~in_range).sum())
        f = f[in_range]
    # Beyond MAX_COORDINATE a cross product would overflow float64: such vertices count as non-finite.
    finite_v = np.all(np.isfinite(p), axis=1) & np.all(np.abs(np.nan_to_num(p)) <= MAX_COORDINATE, axis=1)
    if len(f):
        finite_f = np.all(finite_v[f], axis=1)
        repairs["non-finite triangles dropped"] += int((~finite_f).sum())
        f = f[finite_f]
    if len(f) and not keep_degenerate:
        _, area2 = face_normals(p, f)
        scale = max(float(np.abs(p[finite_v]).max()) if finite_v.any() else 1.0, 1e-30)
        degenerate = ~(area2 > (scale * 1e-12) ** 2)
        repairs["zero-area triangles dropped"] += int(degenerate.sum())
        f = f[~degenerate]
    p = np.where(finite_v[:, None], p, 0.0)

    uvs, normals, tangents = _columns(uvs, nv, 2), _columns(normals, nv, 3), _columns(tangents, nv, 4)
    have_uv = uvs is not None
    uv = uvs if have_uv else np.zeros((nv, 2))
    if have_uv:
        bad_uv = ~np.all(np.isfinite(uv), axis=1)
        repairs["non-finite uvs zeroed"] += int(bad_uv.sum())
        uv[bad_uv] = 0.0

    extras = dict(extras or {})
    if (normals is None or len(normals) != nv) and missing_normals == "flat" and len(f):
        p, uv = p[f].reshape(-1, 3), uv[f].reshape(-1, 2)
        extras = {k: np.asarray(v)[f.reshape(-1)] for k, v in extras.items()}
        f = np.arange(len(p)).reshape(-1, 3)
        nv = len(p)
        tangents = None
    computed = vertex_normals(p, f) if len(f) else np.tile([0.0, 1.0, 0.0], (nv, 1))
    if normals is None or len(normals) != nv:
        if nv:
            repairs["meshes without normals (generated)"] += 1
        n = computed
    else:
        n, bad = _unit(np.asarray(normals, dtype=np.float64).reshape(-1, 3))
        repairs["zero-length or NaN normals replaced"] += int(bad.sum())
        n[bad] = computed[bad]

    t = None
    if tangents is not None and len(tangents) == nv:
        t4 = np.asarray(tangents, dtype=np.float64).reshape(-1, 4)
        txyz = t4[:, :3] - n * np.sum(n * t4[:, :3], axis=1, keepdims=True)
        txyz, bad = _unit(txyz)
        if bad.any():
            repairs["zero-length or NaN tangents replaced"] += int(bad.sum())
            gen, _ = vertex_tangents(p, n, uv, f) if len(f) else (np.zeros((nv, 4)), 0)
            txyz[bad] = gen[bad, :3] if have_uv else _any_perpendicular(n[bad])
        w = np.where(np.nan_to_num(t4[:, 3], nan=1.0) < 0.0, -1.0, 1.0)
        t = np.concatenate([txyz, w[:, None]], axis=1)
    if t is None:
        if have_uv and len(f):
            t, _ = vertex_tangents(p, n, uv, f)
        else:
            t = np.concatenate([_any_perpendicular(n) if nv else np.zeros((0, 3)), np.ones((nv, 1))], axis=1)

    mesh = Mesh(
        name=name,
        positions=p.astype(np.float32),
        normals=n.astype(np.float32),
        uvs=uv.astype(np.float32),
        tangents=t.astype(np.float32),
        indices=f.astype(np.uint32),
        material=material,
        has_uvs=have_uv,
    )
    for key, value in extras.items():
        value = np.asarray(value)
        if key == "morph_deltas":
            value = np.ascontiguousarray(value.transpose(1, 0, 2, 3))  # (N, T, 3, 3) -> (T, N, 3, 3)
        setattr(mesh, key, value.astype(np.uint32 if key == "joints" else np.float32))
    return mesh


def merge(parts: list[tuple]) -> tuple:
    """Concatenate (positions, normals, uvs, indices) tuples into one."""
    ps, ns, uvs, fs = [], [], [], []
    base = 0
    for p, n, uv, f in parts:
        ps.append(p)
        ns.append(n)
        uvs.append(uv)
        fs.append(np.asarray(f) + base)
        base += len(p)
    if not ps:
        return np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 2)), np.zeros((0, 3), int)
    return np.concatenate(ps), np.concatenate(ns), np.concatenate(uvs), np.concatenate(fs)
