"""Procedural primitives for the built-in scenes.

Each function returns a part: (positions (N,3), normals (N,3), uvs (N,2), triangles (M,3)) in
float64, counter-clockwise front faces. UVs are in metres times `uv_scale`, so that tiling
textures keep their size on any part. `place(part, matrix)` moves a part; geometry.merge
concatenates parts.
"""

from __future__ import annotations

import numpy as np

from viewer.scene import transforms

Part = tuple


def place(part: Part, matrix: np.ndarray) -> Part:
    p, n, uv, f = part
    p2 = transforms.transform_points(matrix, p)
    n2 = n @ transforms.normal_matrix(matrix).T
    n2 /= np.maximum(np.linalg.norm(n2, axis=1, keepdims=True), 1e-30)
    if np.linalg.det(matrix[:3, :3]) < 0.0:  # a mirror flips the winding
        f = f[:, ::-1]
    return p2, n2, uv, f


def quad(corner, edge_u, edge_v, uv_scale: float = 1.0, subdiv: tuple = (1, 1)) -> Part:
    """A flat grid spanning corner + s*edge_u + t*edge_v, front face towards edge_u x edge_v."""
    corner, eu, ev = (np.asarray(a, dtype=np.float64) for a in (corner, edge_u, edge_v))
    nu, nv = subdiv
    s, t = np.meshgrid(np.linspace(0, 1, nu + 1), np.linspace(0, 1, nv + 1), indexing="xy")
    s, t = s.ravel(), t.ravel()
    p = corner + s[:, None] * eu + t[:, None] * ev
    normal = np.cross(eu, ev)
    normal /= np.linalg.norm(normal)
    n = np.tile(normal, (len(p), 1))
    uv = np.stack([s * np.linalg.norm(eu), t * np.linalg.norm(ev)], axis=1) * uv_scale
    return p, n, uv, grid_triangles(nu, nv)


def grid_triangles(nu: int, nv: int, flip: bool = False) -> np.ndarray:
    """Two triangles per cell of an (nu + 1) x (nv + 1) vertex grid stored row by row,
    counter-clockwise when u runs right and v up (clockwise with `flip`)."""
    j, i = np.meshgrid(np.arange(nv), np.arange(nu), indexing="ij")
    a = (j * (nu + 1) + i).ravel()
    b, c, d = a + 1, a + nu + 2, a + nu + 1
    f = np.stack([np.stack([a, b, c], 1), np.stack([a, c, d], 1)], axis=1).reshape(-1, 3)
    return f[:, ::-1].copy() if flip else f


def box(size, center=(0.0, 0.0, 0.0), uv_scale: float = 1.0) -> Part:
    """An axis-aligned box with flat faces."""
    sx, sy, sz = (float(v) / 2.0 for v in size)
    c = np.asarray(center, dtype=np.float64)
    faces = [
        ((sx, -sy, sz), (0, 0, -2 * sz), (0, 2 * sy, 0)),  # +X
        ((-sx, -sy, -sz), (0, 0, 2 * sz), (0, 2 * sy, 0)),  # -X
        ((-sx, sy, sz), (2 * sx, 0, 0), (0, 0, -2 * sz)),  # +Y
        ((-sx, -sy, -sz), (2 * sx, 0, 0), (0, 0, 2 * sz)),  # -Y
        ((-sx, -sy, sz), (2 * sx, 0, 0), (0, 2 * sy, 0)),  # +Z
        ((sx, -sy, -sz), (-2 * sx, 0, 0), (0, 2 * sy, 0)),  # -Z
    ]
    from viewer.scene.geometry import merge

    return merge([quad(c + np.array(o), u, v, uv_scale) for o, u, v in faces])


def lathe(profile, segments: int = 32, uv_scale: float = 1.0, smooth: bool = True) -> Part:
    """A surface of revolution about +Y from a (radius, height) profile listed bottom to top."""
    prof = np.asarray(profile, dtype=np.float64)
    r, y = prof[:, 0], prof[:, 1]
    # Profile normals in the (r, y) plane, from the central difference of the profile.
    dr = np.gradient(r)
    dy = np.gradient(y)
    nr, ny = dy, -dr
    length = np.maximum(np.hypot(nr, ny), 1e-30)
    nr, ny = nr / length, ny / length
    ang = np.linspace(0.0, 2.0 * np.pi, segments + 1)
    ca, sa = np.cos(ang), np.sin(ang)
    p = np.stack([r[None, :] * ca[:, None], np.broadcast_to(y, (segments + 1, len(r))), -r[None, :] * sa[:, None]], axis=-1)
    n = np.stack([nr[None, :] * ca[:, None], np.broadcast_to(ny, (segments + 1, len(r))), -nr[None, :] * sa[:, None]], axis=-1)
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(r), np.diff(y)))])
    circumference = 2 * np.pi * max(float(r.max()), 1e-9)
    uv = np.stack(
        [np.broadcast_to(ang[:, None] / (2 * np.pi) * circumference, (segments + 1, len(r))), np.broadcast_to(arc, (segments + 1, len(r)))],
        axis=-1,
    ) * uv_scale
    m = len(r)
    on_axis = 1e-9 * max(float(np.abs(r).max()), 1e-30)  # sin(pi) is 1.2e-16, not 0
    f = []
    for i in range(segments):
        for j in range(m - 1):
            a = i * m + j
            b = (i + 1) * m + j
            # A profile point on the axis (radius 0) is one point for every segment: the
            # triangle that would join it to itself has no area, so it is not made.
            if abs(r[j]) > on_axis:
                f.append((a, b, b + 1))
            if abs(r[j + 1]) > on_axis:
                f.append((a, b + 1, a + 1))
    return p.reshape(-1, 3), n.reshape(-1, 3), uv.reshape(-1, 2), np.array(f, dtype=np.int64)


def cylinder(radius: float, height: float, segments: int = 24, uv_scale: float = 1.0, caps: bool = True) -> Part:
    """A cylinder standing on y = 0 with flat caps."""
    from viewer.scene.geometry import merge

    side = lathe([(radius, 0.0), (radius, height)], segments, uv_scale)
    parts = [side]
    if caps:
        parts += [disc(radius, height, +1, segments, uv_scale), disc(radius, 0.0, -1, segments, uv_scale)]
    return merge(parts)


def disc(radius: float, y: float, facing: int, segments: int = 24, uv_scale: float = 1.0) -> Part:
    ang = np.linspace(0.0, 2.0 * np.pi, segments, endpoint=False)
    ring = np.stack([radius * np.cos(ang), np.full(segments, y), -radius * np.sin(ang)], axis=1)
    p = np.vstack([[0.0, y, 0.0], ring])
    n = np.tile([0.0, float(facing), 0.0], (len(p), 1))
    uv = np.stack([p[:, 0], p[:, 2]], axis=1) * uv_scale
    f = [(0, 1 + i, 1 + (i + 1) % segments) for i in range(segments)]
    f = np.array(f, dtype=np.int64)
    if facing < 0:
        f = f[:, ::-1]
    return p, n, uv, f


def sphere(radius: float, segments: int = 32, rings: int = 16, uv_scale: float = 1.0) -> Part:
    theta = np.linspace(0.0, np.pi, rings + 1)
    # Profile from the south pole (-r) to the north pole (+r).
    profile = np.stack([radius * np.sin(theta), -radius * np.cos(theta)], axis=1)
    p, _, uv, f = lathe(profile, segments, uv_scale)
    n = p / radius
    return p, n, uv, f


def arch_panel(width: float, height: float, radius: float, depth: float, segments: int = 16, uv_scale: float = 1.0) -> Part:
    """A wall panel `width` x `height` (x centred, y from 0) with a semicircular opening of
    `radius` springing from y = 0, extruded from z = -depth/2 to +depth/2. It sits on two
    columns and carries what is above; its soffit (underside of the arch) is included."""
    from viewer.scene.geometry import merge

    hw = width / 2.0
    corner = np.arctan2(height, hw)
    ang = np.unique(np.concatenate([np.linspace(0.0, np.pi, segments + 1), [corner, np.pi - corner]]))
    inner = np.stack([radius * np.cos(ang), radius * np.sin(ang)], axis=1)
    # Where the ray from the centre at each angle leaves the rectangle [-hw, hw] x [0, height].
    c, s = np.cos(ang), np.sin(ang)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_side = np.where(np.abs(c) > 1e-12, hw / np.abs(c), np.inf)
        t_top = np.where(s > 1e-12, height / s, np.inf)
    t = np.minimum(t_side, t_top)
    outer = np.stack([c * t, s * t], axis=1)
    k = len(ang)

    def face(z: float, facing: int) -> Part:
        pts = np.concatenate([inner, outer])
        p = np.column_stack([pts, np.full(len(pts), z)])
        n = np.tile([0.0, 0.0, float(facing)], (len(p), 1))
        uv = pts * uv_scale
        f = []
        for i in range(k - 1):
            a, b, cc, d = i, i + 1, k + i + 1, k + i
            f += [(a, d, cc), (a, cc, b)] if facing > 0 else [(a, cc, d), (a, b, cc)]
        return p, n, uv, np.array(f, dtype=np.int64)

    # The soffit faces the centre of the arch.
    p = np.concatenate([np.column_stack([inner, np.full(k, -depth / 2)]), np.column_stack([inner, np.full(k, depth / 2)])])
    n = np.concatenate([-np.column_stack([np.cos(ang), np.sin(ang), np.zeros(k)])] * 2)
    arc = ang * radius
    uv = np.concatenate([np.column_stack([arc, np.zeros(k)]), np.column_stack([arc, np.full(k, depth)])]) * uv_scale
    f = []
    for i in range(k - 1):
        a, b, cc, d = i, i + 1, k + i + 1, k + i
        f += [(a, b, cc), (a, cc, d)]
    soffit = (p, n, uv, np.array(f, dtype=np.int64))
    return merge([face(depth / 2, +1), face(-depth / 2, -1), soffit])


def cloth(width: float, length: float, folds: int = 4, amplitude: float = 0.08, sag: float = 0.15,
          res: tuple = (48, 32), uv_scale: float = 1.0) -> Part:
    """A banner hanging from y = 0 down to -length, x centred, gently folded in z and with a
    curved lower hem. Front faces +Z; draw it double-sided."""
    nu, nv = res
    s, t = np.meshgrid(np.linspace(0, 1, nu + 1), np.linspace(0, 1, nv + 1), indexing="xy")
    x = (s - 0.5) * width
    hem = 1.0 - sag * (1.0 - (2 * s - 1) ** 2)  # the hem curves up in the middle
    y = -t * length * hem
    z = amplitude * np.sin(s * folds * 2 * np.pi) * (0.3 + 0.7 * t)
    p = np.stack([x, y, z], axis=-1).reshape(-1, 3)
    f = grid_triangles(nu, nv, flip=True)
    from viewer.scene.geometry import vertex_normals

    n = vertex_normals(p, f)
    uv = np.stack([s.ravel() * width, (1 - t.ravel()) * length], axis=1) * uv_scale
    return p, n, uv, f
