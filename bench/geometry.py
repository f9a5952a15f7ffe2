"""Benchmark kin_ros.geometry beside scipy.spatial.transform, transforms3d and a numpy floor.

Prints a Markdown section (measure | kin_ros | peer or floor | ratio | goal). Every figure is
measured in this run, on the same inputs. Timings are printed, never asserted.

Goals: single-object calls at least as fast as scipy's single-object calls
(ratio <= 1); ``Transform.apply`` on 1e6 points within 3x of a plain numpy copy of the same
arrays (the memory-bound floor).
"""

from pathlib import Path
import sys
import timeit

import numpy as np
from scipy.spatial.transform import RigidTransform, Rotation, Slerp
import transforms3d.affines as t3a
import transforms3d.euler as t3e
import transforms3d.quaternions as t3q

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from kin_ros.geometry import Quaternion, Transform, matrix_to_rpy, rpy_to_matrix  # noqa: E402

N_POINTS = 1_000_000


def per_call_us(fn, min_time: float = 0.25, repeat: int = 5) -> float:
    """Return the best per-call time of ``fn`` in microseconds."""
    timer = timeit.Timer(fn)
    n, took = timer.autorange()
    n = max(1, int(n * min_time / max(took, 1e-9)))
    return min(timer.repeat(repeat=repeat, number=n)) / n * 1e6


def best_ms(fn, repeat: int = 15) -> float:
    """Return the best wall time of one call of ``fn`` in milliseconds."""
    fn()
    return min(timeit.repeat(fn, number=1, repeat=repeat)) * 1e3


def fmt_us(us: float) -> str:
    """Format microseconds."""
    return f'{us:.2f} µs'


def main() -> None:
    a = Quaternion.from_rpy(0.1, 0.2, 0.3)
    b = Quaternion.from_rpy(-0.3, 0.5, 1.0)
    sa, sb = Rotation.from_quat(a.xyzw), Rotation.from_quat(b.xyzw)  # scipy: scalar last
    ta, tb = a.wxyz, b.wxyz  # transforms3d: scalar first, numpy arrays
    R = a.to_matrix()
    rows: list[tuple[str, str, str, str, str]] = []

    def single(name: str, ours, scipy_fn, t3d_fn) -> None:
        k = per_call_us(ours)
        s = per_call_us(scipy_fn)
        t = per_call_us(t3d_fn)
        rows.append((name, fmt_us(k), f'scipy {fmt_us(s)}', f'{k / s:.2f}', '<= 1 (scipy)'))
        rows.append((name, fmt_us(k), f'transforms3d {fmt_us(t)}', f'{k / t:.2f}', '-'))

    single('quaternion product', lambda: a * b, lambda: sa * sb, lambda: t3q.qmult(ta, tb))
    single('quaternion -> matrix', a.to_matrix, sa.as_matrix, lambda: t3q.quat2mat(ta))
    single('matrix -> quaternion', lambda: Quaternion.from_matrix(R),
           lambda: Rotation.from_matrix(R), lambda: t3q.mat2quat(R))
    single('rpy -> matrix', lambda: rpy_to_matrix(0.1, 0.2, 0.3),
           lambda: Rotation.from_euler('xyz', (0.1, 0.2, 0.3)).as_matrix(),
           lambda: t3e.euler2mat(0.1, 0.2, 0.3, 'sxyz'))
    single('matrix -> rpy', lambda: matrix_to_rpy(R),
           lambda: Rotation.from_matrix(R).as_euler('xyz'),
           lambda: t3e.mat2euler(R, 'sxyz'))

    # Extra single-object figures users meet in a transform tree.
    k = per_call_us(lambda: a.slerp(b, 0.3))
    spl = Slerp([0.0, 1.0], Rotation.from_quat([a.xyzw, b.xyzw]))
    s = per_call_us(lambda: spl(0.3))
    rows.append(('slerp', fmt_us(k), f'scipy Slerp {fmt_us(s)}', f'{k / s:.2f}', '<= 1 (scipy)'))
    T1 = Transform(a, (1.0, 2.0, 3.0))
    T2 = Transform(b, (-1.0, 0.5, 2.0))
    S1 = RigidTransform.from_components((1.0, 2.0, 3.0), sa)
    S2 = RigidTransform.from_components((-1.0, 0.5, 2.0), sb)
    k = per_call_us(lambda: T1 * T2)
    s = per_call_us(lambda: S1 * S2)
    rows.append(('Transform * Transform', fmt_us(k), f'scipy RigidTransform {fmt_us(s)}',
                 f'{k / s:.2f}', '<= 1 (scipy)'))
    k = per_call_us(T1.inverse)
    s = per_call_us(S1.inv)
    rows.append(('Transform.inverse', fmt_us(k), f'scipy RigidTransform {fmt_us(s)}',
                 f'{k / s:.2f}', '<= 1 (scipy)'))

    # Bulk: 1e6 points.
    pts = np.random.default_rng(0).normal(size=(N_POINTS, 3))
    ours = best_ms(lambda: T1.apply(pts))
    floor = best_ms(pts.copy)
    scipy_ms = best_ms(lambda: S1.apply(pts))
    M = t3a.compose((1.0, 2.0, 3.0), t3q.quat2mat(ta), (1.0, 1.0, 1.0))
    t3d_ms = best_ms(lambda: pts @ M[:3, :3].T + M[:3, 3])
    check = np.abs(T1.apply(pts) - S1.apply(pts)).max()
    rows.append(('Transform.apply, 1e6 points', f'{ours:.2f} ms',
                 f'numpy copy (floor) {floor:.2f} ms', f'{ours / floor:.2f}', '<= 3 (floor)'))
    rows.append(('Transform.apply, 1e6 points', f'{ours:.2f} ms',
                 f'scipy RigidTransform.apply {scipy_ms:.2f} ms', f'{ours / scipy_ms:.2f}', '-'))
    rows.append(('Transform.apply, 1e6 points', f'{ours:.2f} ms',
                 f'transforms3d matrix, p @ R.T + t {t3d_ms:.2f} ms', f'{ours / t3d_ms:.2f}',
                 '-'))

    print('## Geometry')
    print()
    print('Per-call cost of single objects (best of 5 timing loops) and of one transform of '
          f'{N_POINTS:,} points (best of 15), in the same run. Ratio = kin_ros / peer '
          '(below 1: kin_ros faster).')
    print()
    print('| measure | kin_ros | peer or floor | ratio | goal |')
    print('|---|---|---|---|---|')
    for row in rows:
        print('| ' + ' | '.join(row) + ' |')
    print()
    singles = [r for r in rows if r[4] == '<= 1 (scipy)']
    met = sum(float(r[3]) <= 1.0 for r in singles)
    floor_ratio = ours / floor
    print(f'Goals: {met}/{len(singles)} single-object calls at least as fast as scipy; '
          f'apply on 1e6 points at {floor_ratio:.2f}x the memory-bound floor '
          f'({"met" if floor_ratio <= 3 else "NOT met"}, goal <= 3x). '
          f'Max |kin_ros - scipy| over the 1e6 points: {check:.1e} m.')


if __name__ == '__main__':
    main()
