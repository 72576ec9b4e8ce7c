"""4x4 transforms in float64, math order (M @ column vector), built with pyglm.

OpenGL conventions: view space looks down -Z, clip depth in [-1, 1].
"""

from __future__ import annotations

from pyglm import glm
import numpy as np


def _np(m) -> np.ndarray:
    return np.array(m, dtype=np.float64)


def look_at(eye, target, up=(0.0, 1.0, 0.0)) -> np.ndarray:
    eye, target, up = (np.asarray(v, dtype=np.float64) for v in (eye, target, up))
    forward = target - eye
    if np.linalg.norm(forward) == 0.0:
        forward = np.array([0.0, 0.0, -1.0])
    # An up vector parallel to the view direction would make the basis degenerate.
    if np.linalg.norm(np.cross(forward, up)) < 1e-12 * np.linalg.norm(forward) * max(np.linalg.norm(up), 1e-300):
        up = np.array([0.0, 0.0, -1.0]) if abs(forward[1]) > abs(forward[2]) else np.array([0.0, 1.0, 0.0])
    return _np(glm.lookAt(glm.dvec3(*eye), glm.dvec3(*(eye + forward)), glm.dvec3(*up)))


def perspective(fov_y_deg: float, aspect: float, near: float, far: float) -> np.ndarray:
    """OpenGL's perspective projection (as gluPerspective), in float64. An infinite `far` gives
    the limit far -> inf, which glTF uses for a camera without zfar."""
    f = 1.0 / np.tan(np.radians(fov_y_deg) / 2.0)
    p = np.zeros((4, 4))
    p[0, 0], p[1, 1], p[3, 2] = f / aspect, f, -1.0
    if np.isinf(far):
        p[2, 2], p[2, 3] = -1.0, -2.0 * near
    else:
        p[2, 2], p[2, 3] = (far + near) / (near - far), 2.0 * far * near / (near - far)
    return p


def orthographic(half_height: float, aspect: float, near: float, far: float) -> np.ndarray:
    """OpenGL's orthographic projection of a view volume 2 half_height high, centred on the axis."""
    p = np.eye(4)
    p[0, 0], p[1, 1] = 1.0 / (half_height * aspect), 1.0 / half_height
    p[2, 2], p[2, 3] = -2.0 / (far - near), -(far + near) / (far - near)
    return p


def is_orthographic(projection: np.ndarray) -> bool:
    return projection[3, 2] == 0.0


def reversed_z(projection: np.ndarray, near: float, far: float) -> np.ndarray:
    """`projection` with its depth row replaced so that, with clip control [0, 1], view depth
    `near` maps to 1 and `far` to 0. Floats are densest near 0, and 1/z is densest near the
    camera: the two cancel, and a 32-bit float depth buffer keeps about the same relative
    precision at every distance (Reed 2015, "Depth Precision Visualized"). With an infinite far
    the depth is near / d, which reaches 0 only at infinity; an orthographic depth is linear."""
    p = np.array(projection, dtype=np.float64)
    p[2, :] = 0.0
    if is_orthographic(projection):
        p[2, 2], p[2, 3] = 1.0 / (far - near), far / (far - near)
    elif np.isinf(far):
        p[2, 3] = near
    else:
        p[2, 2] = near / (far - near)
        p[2, 3] = far * near / (far - near)
    return p


def box_corners(lo, hi) -> np.ndarray:
    """(8, 3) float64 corners of the axis-aligned box [lo, hi]."""
    lo, hi = np.asarray(lo, np.float64), np.asarray(hi, np.float64)
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])


def translation(t) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = t
    return m


def scaling(s) -> np.ndarray:
    s = np.broadcast_to(np.asarray(s, dtype=np.float64), (3,))
    return np.diag([s[0], s[1], s[2], 1.0])


def rotation_axis_angle(axis, angle_rad: float) -> np.ndarray:
    return _np(glm.rotate(glm.dmat4(1.0), float(angle_rad), glm.dvec3(*axis)))


def rotation_quat(q_xyzw) -> np.ndarray:
    """Rotation matrix from a glTF quaternion (x, y, z, w); normalised first."""
    x, y, z, w = (float(v) for v in q_xyzw)
    n = np.sqrt(x * x + y * y + z * z + w * w)
    if n == 0.0 or not np.isfinite(n):
        return np.eye(4)
    return _np(glm.mat4_cast(glm.dquat(w / n, x / n, y / n, z / n)))


def trs(t=(0.0, 0.0, 0.0), r_xyzw=(0.0, 0.0, 0.0, 1.0), s=(1.0, 1.0, 1.0)) -> np.ndarray:
    """glTF node transform T * R * S."""
    if tuple(r_xyzw) == (0.0, 0.0, 0.0, 1.0) and tuple(s) == (1.0, 1.0, 1.0):
        return translation(t)  # most nodes: a translation at most (and glm's quaternion costs 0.1 ms)
    return translation(t) @ rotation_quat(r_xyzw) @ scaling(s)


def trs_many(t: np.ndarray, r_xyzw: np.ndarray, s: np.ndarray) -> np.ndarray:
    """(K, 4, 4) T * R * S for K translations, unit quaternions (x, y, z, w; normalised here) and
    scales at once."""
    q = np.asarray(r_xyzw, dtype=np.float64)
    q = q / np.where(np.linalg.norm(q, axis=1, keepdims=True) > 0, np.linalg.norm(q, axis=1, keepdims=True), 1.0)
    x, y, z, w = q.T
    rot = np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
                    2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
                    2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], axis=1).reshape(-1, 3, 3)
    out = np.zeros((len(q), 4, 4))
    out[:, :3, :3] = rot * np.asarray(s, dtype=np.float64)[:, None, :]
    out[:, :3, 3] = t
    out[:, 3, 3] = 1.0
    return out


def normal_matrix(m: np.ndarray) -> np.ndarray:
    """Inverse transpose of the upper 3x3, safe for singular matrices."""
    a = m[:3, :3]
    try:
        inv = np.linalg.inv(a)
    except np.linalg.LinAlgError:
        inv = np.linalg.pinv(a)
    return inv.T


def transform_points(m: np.ndarray, p: np.ndarray) -> np.ndarray:
    p = np.asarray(p, dtype=np.float64)
    return p @ m[:3, :3].T + m[:3, 3]


def gl_bytes(m: np.ndarray) -> bytes:
    """Column-major float32 bytes, the layout a GLSL mat4/mat3 uniform expects."""
    return np.ascontiguousarray(np.asarray(m, dtype=np.float32).T).tobytes()


def decompose(m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(translation, rotation quaternion (x, y, z, w), scale) of an affine matrix without shear."""
    t = np.asarray(m[:3, 3], dtype=np.float64)
    a = np.asarray(m[:3, :3], dtype=np.float64)
    s = np.linalg.norm(a, axis=0)
    if np.linalg.det(a) < 0:
        s[0] = -s[0]
    r = a / np.where(s == 0, 1.0, s)
    q = glm.quat_cast(glm.dmat3(*[glm.dvec3(*r[:, i]) for i in range(3)]))
    return t, np.array([q.x, q.y, q.z, q.w]), s


def placement(matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A node's world position and the direction its -Z axis points (where a light shines)."""
    d = -np.asarray(matrix[:3, 2], dtype=np.float64)
    n = np.linalg.norm(d)
    return np.asarray(matrix[:3, 3], dtype=np.float64), (d / n if n > 0 else np.array([0.0, 0.0, -1.0]))
