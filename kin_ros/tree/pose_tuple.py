"""Rigid transforms as plain float tuples, the buffer's hot-path representation.

A :data:`PoseTuple` is the 7-tuple ``(qw, qx, qy, qz, tx, ty, tz)``: a unit quaternion (scalar
first) and a translation in metres, ``T_a_b`` mapping coordinates in frame b into frame a. Plain
floats make composing a handful of transforms several times cheaper than numpy arrays or
objects would; the buffer converts to :class:`kin_ros.geometry.Transform` only at its API boundary.
"""

from math import acos, sin, sqrt

#: ``(qw, qx, qy, qz, tx, ty, tz)`` of ``T_a_b``: unit quaternion scalar first, metres.
PoseTuple = tuple[float, float, float, float, float, float, float]

IDENTITY: PoseTuple = (1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)

# Above this |cos(half angle)| two rotations are so close that slerp's weights lose precision;
# normalised linear interpolation then agrees with slerp to ~1e-13.
_SLERP_LINEAR_ABOVE = 1.0 - 1e-10


def compose(a: PoseTuple, b: PoseTuple) -> PoseTuple:
    """Return ``a * b`` (``T_x_z = T_x_y * T_y_z``)."""
    aw, ax, ay, az, atx, aty, atz = a
    bw, bx, by, bz, vx, vy, vz = b
    # Rotate b's translation by a's rotation: v + 2w(u x v) + 2u x (u x v).
    cx = 2.0 * (ay * vz - az * vy)
    cy = 2.0 * (az * vx - ax * vz)
    cz = 2.0 * (ax * vy - ay * vx)
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        vx + aw * cx + ay * cz - az * cy + atx,
        vy + aw * cy + az * cx - ax * cz + aty,
        vz + aw * cz + ax * cy - ay * cx + atz,
    )


def inverse(a: PoseTuple) -> PoseTuple:
    """Return ``a⁻¹`` (``T_b_a`` from ``T_a_b``)."""
    aw, ax, ay, az, tx, ty, tz = a
    # Rotate -t by the conjugate (w, -u).
    ux, uy, uz = -ax, -ay, -az
    vx, vy, vz = -tx, -ty, -tz
    cx = 2.0 * (uy * vz - uz * vy)
    cy = 2.0 * (uz * vx - ux * vz)
    cz = 2.0 * (ux * vy - uy * vx)
    return (aw, ux, uy, uz,
            vx + aw * cx + uy * cz - uz * cy,
            vy + aw * cy + uz * cx - ux * cz,
            vz + aw * cz + ux * cy - uy * cx)


def inverse_compose(a: PoseTuple, b: PoseTuple) -> PoseTuple:
    """Return ``a⁻¹ * b`` without forming the inverse (``T_y_z`` from ``T_x_y``, ``T_x_z``)."""
    aw, ax, ay, az, atx, aty, atz = a
    bw, bx, by, bz, btx, bty, btz = b
    ax, ay, az = -ax, -ay, -az
    vx, vy, vz = btx - atx, bty - aty, btz - atz
    cx = 2.0 * (ay * vz - az * vy)
    cy = 2.0 * (az * vx - ax * vz)
    cz = 2.0 * (ax * vy - ay * vx)
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        vx + aw * cx + ay * cz - az * cy,
        vy + aw * cy + az * cx - ax * cz,
        vz + aw * cz + ax * cy - ay * cx,
    )


def interpolate(a: PoseTuple, b: PoseTuple, ratio: float) -> PoseTuple:
    """Interpolate two poses: lerp of translation, shortest-arc slerp of rotation.

    ``ratio`` 0 gives ``a``, 1 gives ``b``; the result is what tf2's ``TimeCache`` gives between
    two samples.
    """
    aw, ax, ay, az, atx, aty, atz = a
    bw, bx, by, bz, btx, bty, btz = b
    dot = aw * bw + ax * bx + ay * by + az * bz
    if dot < 0.0:
        dot = -dot
        bw, bx, by, bz = -bw, -bx, -by, -bz
    if dot < _SLERP_LINEAR_ABOVE:
        theta = acos(dot)
        s = sqrt(1.0 - dot * dot)
        wa = sin((1.0 - ratio) * theta) / s
        wb = sin(ratio * theta) / s
        qw, qx, qy, qz = (wa * aw + wb * bw, wa * ax + wb * bx,
                          wa * ay + wb * by, wa * az + wb * bz)
    else:
        wa = 1.0 - ratio
        qw, qx, qy, qz = (wa * aw + ratio * bw, wa * ax + ratio * bx,
                          wa * ay + ratio * by, wa * az + ratio * bz)
        n = 1.0 / sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        qw, qx, qy, qz = qw * n, qx * n, qy * n, qz * n
    return (qw, qx, qy, qz,
            atx + ratio * (btx - atx), aty + ratio * (bty - aty), atz + ratio * (btz - atz))


def tf2_sign(p: PoseTuple) -> PoseTuple:
    """Return ``p`` with its quaternion's sign chosen as tf2 returns it (same rotation).

    tf2 keeps a looked-up rotation as a 3x3 matrix and converts it back with Shepperd's method:
    when the trace is positive ``w`` comes out positive, otherwise the component of the largest
    diagonal element (x, y or z, first one on ties) does. The diagonal is computed as tf2's
    ``Matrix3x3::setRotation`` computes it, so the branch is tf2's also at its boundaries.
    """
    w, x, y, z = p[0], p[1], p[2], p[3]
    s = 2.0 / (w * w + x * x + y * y + z * z)
    xx, yy, zz = x * (x * s), y * (y * s), z * (z * s)
    m00, m11, m22 = 1.0 - (yy + zz), 1.0 - (xx + zz), 1.0 - (xx + yy)
    if m00 + m11 + m22 > 0.0:
        key = w
    elif m00 < m11:
        key = z if m11 < m22 else y
    else:
        key = z if m00 < m22 else x
    if key < 0.0:
        return (-w, -x, -y, -z, p[4], p[5], p[6])
    return p


def rotation_matrix(q: tuple[float, float, float, float]) -> list[list[float]]:
    """Return the 3x3 rotation matrix (row-major nested lists) of a unit quaternion ``wxyz``."""
    w, x, y, z = q
    return [
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
        [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
        [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
    ]
