"""Numpy versions of the pose-tuple math, for looking up one path at many stamps at once.

Arrays: quaternions ``(N, 4)`` scalar first, translations ``(N, 3)`` in metres.
"""

import numpy as np

_SLERP_LINEAR_ABOVE = 1.0 - 1e-10


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Return the Hamilton products ``a * b`` of two ``(N, 4)`` arrays (wxyz)."""
    aw, ax, ay, az = a[:, 0], a[:, 1], a[:, 2], a[:, 3]
    bw, bx, by, bz = b[:, 0], b[:, 1], b[:, 2], b[:, 3]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[:, 0] = aw * bw - ax * bx - ay * by - az * bz
    out[:, 1] = aw * bx + ax * bw + ay * bz - az * by
    out[:, 2] = aw * by - ax * bz + ay * bw + az * bx
    out[:, 3] = aw * bz + ax * by - ay * bx + az * bw
    return out


def quat_rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors ``v`` ``(N, 3)`` by unit quaternions ``q`` ``(N, 4)``."""
    u = q[:, 1:]
    c = 2.0 * np.cross(u, v)
    return v + q[:, :1] * c + np.cross(u, c)


def compose(qa: np.ndarray, ta: np.ndarray, qb: np.ndarray,
            tb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return ``a * b`` for stacks of transforms given as (quaternions, translations)."""
    return quat_multiply(qa, qb), quat_rotate(qa, tb) + ta


def inverse_compose(qa: np.ndarray, ta: np.ndarray, qb: np.ndarray,
                    tb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return ``a⁻¹ * b`` for stacks of transforms."""
    qc = qa * np.array([1.0, -1.0, -1.0, -1.0])
    return quat_multiply(qc, qb), quat_rotate(qc, tb - ta)


def interpolate(q0: np.ndarray, t0: np.ndarray, q1: np.ndarray, t1: np.ndarray,
                r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Interpolate row-wise: lerp of translations, shortest-arc slerp of rotations, ratio ``r``."""
    dot = np.einsum('ij,ij->i', q0, q1)
    neg = dot < 0.0
    if neg.any():
        q1 = np.where(neg[:, None], -q1, q1)
        dot = np.abs(dot)
    lin = dot >= _SLERP_LINEAR_ABOVE
    theta = np.arccos(np.minimum(dot, 1.0))
    s = np.sqrt(np.maximum(1.0 - dot * dot, 0.0))
    s[lin] = 1.0
    wa = np.sin((1.0 - r) * theta) / s
    wb = np.sin(r * theta) / s
    if lin.any():
        wa[lin] = 1.0 - r[lin]
        wb[lin] = r[lin]
    q = wa[:, None] * q0 + wb[:, None] * q1
    if lin.any():
        # A row at ratio 0 (a stamp of a sample) is the sample itself, bit for bit, as the
        # scalar lookup returns it: renormalised it could flip tf2's sign at a tie.
        lin &= r != 0.0
        q[lin] /= np.linalg.norm(q[lin], axis=1)[:, None]
    return q, t0 + r[:, None] * (t1 - t0)


def tf2_sign(q: np.ndarray) -> np.ndarray:
    """Flip rows of ``q`` ``(N, 4)`` wxyz to the sign tf2 returns (see ``pose_tuple.tf2_sign``)."""
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    s = 2.0 / (w * w + x * x + y * y + z * z)
    xx, yy, zz = x * (x * s), y * (y * s), z * (z * s)
    m00, m11, m22 = 1.0 - (yy + zz), 1.0 - (xx + zz), 1.0 - (xx + yy)
    key = np.where(m00 < m11, np.where(m11 < m22, z, y), np.where(m00 < m22, z, x))
    key = np.where(m00 + m11 + m22 > 0.0, w, key)
    return np.where((key < 0.0)[:, None], -q, q)
