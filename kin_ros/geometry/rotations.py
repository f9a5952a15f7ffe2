"""Elementary rotations, rotation-matrix checks and the projection onto SO(3).

All angles are in radians. A rotation matrix ``R_a_b`` (3, 3) maps directions given in frame b
into frame a; its columns are the axes of b expressed in a.
"""

import math
from typing import Sequence

import numpy as np

from kin_ros.geometry.errors import GeometryError

#: Orthonormality tolerance of every constructor that takes a matrix: ``max |R^T R - I|`` and
#: ``|det R - 1|`` up to this are accepted (and re-orthonormalised), beyond it they raise.
ROTATION_TOL = 1e-6

# Below this orthonormality error a matrix is used as it is; above it, it is projected first.
_EXACT_TOL = 1e-12


def _finite_angle(angle: float, where: str) -> float:
    value = float(angle)
    if not math.isfinite(value):
        raise GeometryError(f'{where}: angle must be finite, got {value!r}')
    return value


def rot_x(angle: float) -> np.ndarray:
    """Return the (3, 3) rotation of ``angle`` radians about the x axis."""
    a = _finite_angle(angle, 'rot_x')
    c, s = math.cos(a), math.sin(a)
    return np.array((1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)).reshape(3, 3)


def rot_y(angle: float) -> np.ndarray:
    """Return the (3, 3) rotation of ``angle`` radians about the y axis."""
    a = _finite_angle(angle, 'rot_y')
    c, s = math.cos(a), math.sin(a)
    return np.array((c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)).reshape(3, 3)


def rot_z(angle: float) -> np.ndarray:
    """Return the (3, 3) rotation of ``angle`` radians about the z axis."""
    a = _finite_angle(angle, 'rot_z')
    c, s = math.cos(a), math.sin(a)
    return np.array((c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)).reshape(3, 3)


def as_matrix(m: object, shape: tuple[int, ...], where: str) -> np.ndarray:
    """Return ``m`` as a finite float array of ``shape``, else raise GeometryError at ``where``."""
    try:
        arr = np.asarray(m, dtype=float)
    except (TypeError, ValueError) as exc:
        raise GeometryError(f'{where}: expected a numeric array of shape {shape}: {exc}') from None
    if arr.shape != shape:
        raise GeometryError(f'{where}: expected shape {shape}, got {arr.shape}')
    if not np.isfinite(arr).all():
        raise GeometryError(f'{where}: entries must be finite (no NaN or inf), got {arr.tolist()}')
    return arr


def as_vector3(v: object, where: str) -> tuple[float, float, float]:
    """Return a 3-vector as three finite Python floats or raise GeometryError naming ``where``."""
    if isinstance(v, np.ndarray):
        if v.shape != (3,):
            raise GeometryError(f'{where}: expected a 3-vector, got shape {v.shape}')
        x, y, z = v.tolist()
    else:
        try:
            x, y, z = v  # type: ignore[misc]
        except (TypeError, ValueError):
            shape = np.shape(v) if not isinstance(v, (str, bytes)) else '(string)'
            raise GeometryError(f'{where}: expected a 3-vector, got shape {shape}') from None
    try:
        x, y, z = float(x), float(y), float(z)
    except (TypeError, ValueError) as exc:
        raise GeometryError(f'{where}: expected a numeric 3-vector: {exc}') from None
    if x * 0.0 + y * 0.0 + z * 0.0 != 0.0:
        raise GeometryError(f'{where}: entries must be finite (no NaN or inf), got {[x, y, z]}')
    return x, y, z


def as_points(points: object, where: str) -> np.ndarray:
    """Return an (N, 3) float array (a (3,) input becomes (1, 3)); raise GeometryError otherwise.

    Bulk arrays are not scanned for NaN (that would cost a pass over memory): NaN in, NaN out.
    """
    try:
        arr = np.asarray(points, dtype=float)
    except (TypeError, ValueError) as exc:
        raise GeometryError(f'{where}: expected an (N, 3) numeric array: {exc}') from None
    if arr.ndim == 1 and arr.shape == (3,):
        return arr[np.newaxis, :]
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise GeometryError(f'{where}: expected shape (3,) or (N, 3), got {arr.shape}')
    return arr


# Rows per block of rotate_points: 16384 x 3 doubles (384 KiB) stay in L2 between the product
# and the addition of the translation.
_BLOCK = 16384


def rotate_points(R: np.ndarray, points: np.ndarray,
                  t: tuple[float, float, float] | None = None) -> np.ndarray:
    """Return ``points @ R.T (+ t)`` for an (N, 3) float array, as a new (N, 3) array.

    Works in row blocks so each block is multiplied and translated while it is in cache, and
    adds the translation over a tiled row (a (N, 3) + (3,) broadcast has a slow inner loop).
    """
    n = points.shape[0]
    rt = np.ascontiguousarray(R.T)
    out = np.empty((n, 3))
    if n == 0:
        return out
    tile = None if t is None else np.tile(np.asarray(t, dtype=float), min(n, _BLOCK))
    for i in range(0, n, _BLOCK):
        j = min(i + _BLOCK, n)
        block = out[i:j]
        np.matmul(points[i:j], rt, out=block)
        if tile is not None:
            flat = block.reshape(-1)
            flat += tile[:flat.shape[0]]
    return out


def orthonormality_floats(m: Sequence[Sequence[float]]) -> tuple[float, float]:
    """Return ``(max |R^T R - I|, det R)`` of a 3x3 matrix given as nested float rows."""
    (a1, b1, c1), (a2, b2, c2), (a3, b3, c3) = m
    # Columns a, b, c.
    err = max(abs(a1 * a1 + a2 * a2 + a3 * a3 - 1.0),
              abs(b1 * b1 + b2 * b2 + b3 * b3 - 1.0),
              abs(c1 * c1 + c2 * c2 + c3 * c3 - 1.0),
              abs(a1 * b1 + a2 * b2 + a3 * b3),
              abs(a1 * c1 + a2 * c2 + a3 * c3),
              abs(b1 * c1 + b2 * c2 + b3 * c3))
    det = (a1 * (b2 * c3 - b3 * c2) - b1 * (a2 * c3 - a3 * c2) + c1 * (a2 * b3 - a3 * b2))
    return err, det


def is_rotation_matrix(R: object, tol: float = ROTATION_TOL) -> bool:
    """Return True if ``R`` is a finite (3, 3) matrix with orthonormal columns and det +1.

    Both ``max |R^T R - I|`` and ``|det R - 1|`` must be at most ``tol``. Anything else
    (wrong shape, NaN, a reflection) gives False, never an exception.
    """
    try:
        arr = np.asarray(R, dtype=float)
    except (TypeError, ValueError):
        return False
    if arr.shape != (3, 3) or not np.isfinite(arr).all():
        return False
    err, det = orthonormality_floats(arr.tolist())
    return err <= tol and abs(det - 1.0) <= tol


def nearest_rotation(M: object) -> np.ndarray:
    """Return the rotation matrix closest to ``M`` in the Frobenius norm (SVD projection).

    ``M = U S V^T`` gives ``R = U diag(1, 1, det(U V^T)) V^T``. Use it for matrices that are
    rotations only to a few digits (such as matrices printed to 4 digits) before passing them
    to the strict constructors. Raises GeometryError for a wrong shape, non-finite entries, or
    rank < 2 (no unique nearest rotation).
    """
    arr = as_matrix(M, (3, 3), 'nearest_rotation')
    u, s, vt = np.linalg.svd(arr)
    if not s[1] > 1e-12 * max(s[0], 1e-300):
        raise GeometryError('nearest_rotation: matrix has rank < 2 (singular values '
                            f'{s.tolist()}), so no unique nearest rotation exists')
    d = np.sign(np.linalg.det(u @ vt)) or 1.0
    return (u * np.array([1.0, 1.0, d])) @ vt


def rotation_floats(R: object, where: str, tol: float = ROTATION_TOL) -> list[list[float]]:
    """Validate a rotation matrix and return it as nested float rows, re-orthonormalised.

    Accepts ``max |R^T R - I| <= tol`` and ``|det R - 1| <= tol``; a matrix that is not exactly
    orthonormal (error above 1e-12) is replaced by its nearest rotation. Raises GeometryError
    otherwise with the orthonormality error and determinant, pointing to ``nearest_rotation``.
    """
    arr = as_matrix(R, (3, 3), where)
    rows = arr.tolist()
    err, det = orthonormality_floats(rows)
    if err <= _EXACT_TOL and abs(det - 1.0) <= _EXACT_TOL:
        return rows
    if err > tol or abs(det - 1.0) > tol:
        raise GeometryError(
            f'{where}: not a rotation matrix within tolerance {tol:g}: orthonormality error '
            f'max|R^T R - I| = {err:.3g}, determinant = {det:.6g}. If it is a rotation known '
            'only to a few digits, project it first with kin_ros.geometry.nearest_rotation(R).')
    return nearest_rotation(arr).tolist()


def validate_rotation_matrix(R: object, where: str = 'rotation matrix',
                             tol: float = ROTATION_TOL) -> np.ndarray:
    """Return ``R`` as a re-orthonormalised (3, 3) array, or raise GeometryError (see above)."""
    return np.array(rotation_floats(R, where, tol))
