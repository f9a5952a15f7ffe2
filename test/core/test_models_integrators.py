"""Integrators: closed forms (line, circle), the small-w limit, a fine reference, fleets."""

import math

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

from kin_ros.models import METHODS, arc_pose, integrate, integrate_fleet, sinc, wrap_angle

finite = st.floats(-10.0, 10.0, allow_nan=False)
yaws = st.floats(-math.pi, math.pi, allow_nan=False)


def closed_arc(x0, y0, yaw0, v, w, t):
    """Return the arc formula (v/w)(sin(yaw + w t) - sin yaw), ... (exact, valid for w != 0)."""
    r = v / w
    return (x0 + r * (math.sin(yaw0 + w * t) - math.sin(yaw0)),
            y0 - r * (math.cos(yaw0 + w * t) - math.cos(yaw0)), yaw0 + w * t)


@pytest.mark.parametrize('method', METHODS)
def test_straight_line_all_methods(method):
    # A straight line: x += v dt cos(yaw), y += v dt sin(yaw).
    p = integrate((1.0, -2.0, 0.3), 0.5, 0.0, 4.0, method)
    assert p.x == pytest.approx(1.0 + 2.0 * math.cos(0.3), abs=1e-15)
    assert p.y == pytest.approx(-2.0 + 2.0 * math.sin(0.3), abs=1e-15)
    assert p.yaw == 0.3


def test_exact_matches_closed_arc_in_one_step_and_many():
    x0, y0, yaw0, v, w = 0.5, 1.0, 0.7, 0.8, -0.35
    ref = closed_arc(x0, y0, yaw0, v, w, 3.0)
    one = integrate((x0, y0, yaw0), v, w, 3.0)
    pose = (x0, y0, yaw0)
    for _ in range(300):
        pose = integrate(pose, v, w, 0.01)
    for p in (one, pose):
        assert p.x == pytest.approx(ref[0], abs=1e-12)
        assert p.y == pytest.approx(ref[1], abs=1e-12)
        assert p.yaw == pytest.approx(wrap_angle(ref[2]), abs=1e-12)


def test_worked_example_turn_one_second():
    # v = 0.1 m/s, w = 0.05 rad/s (the worked example), from the origin for 1 s.
    p = integrate((0.0, 0.0, 0.0), 0.1, 0.05, 1.0)
    assert p.x == pytest.approx(2.0 * math.sin(0.05), rel=1e-14)
    assert p.y == pytest.approx(2.0 * (1.0 - math.cos(0.05)), rel=1e-12)
    assert p.yaw == pytest.approx(0.05, rel=1e-15)


@pytest.mark.parametrize('n', [1, 2, 3, 7, 50, 997, 10000])
def test_exact_closes_full_circle_whatever_dt(n):
    v, w = 1.3, 0.9
    period = 2.0 * math.pi / w
    pose = (2.0, -1.0, 0.4)
    for _ in range(n):
        pose = integrate(pose, v, w, period / n)
    assert math.hypot(pose[0] - 2.0, pose[1] + 1.0) < 1e-9
    assert abs(wrap_angle(pose[2] - 0.4)) < 1e-9


def test_exact_closes_circle_with_uneven_steps():
    v, w = 0.7, -1.7
    period = 2.0 * math.pi / abs(w)
    rng = np.random.default_rng(1)
    steps = rng.uniform(0.001, 0.05, 3000)
    steps = steps[np.cumsum(steps) < period]
    steps = np.append(steps, period - steps.sum())
    pose = (0.0, 0.0, 0.0)
    for dt in steps:
        pose = integrate(pose, v, w, float(dt))
    assert math.hypot(pose[0], pose[1]) < 1e-9


def test_small_w_keeps_full_precision():
    # (v/w)(cos yaw - cos(yaw + w dt)) cancels to 0 here in floats; the arc is w dt^2 v / 2.
    w = 1e-10
    naive_y = closed_arc(0.0, 0.0, 0.0, 1.0, w, 1.0)[1]
    assert naive_y == 0.0  # the printed formula lost everything
    p = integrate((0.0, 0.0, 0.0), 1.0, w, 1.0)
    assert p.y == pytest.approx(0.5 * w, rel=1e-12)
    assert p.x == 1.0


def test_small_w_converges_smoothly_to_straight_line():
    straight = integrate((0.0, 0.0, 1.0), 2.0, 0.0, 1.5)
    for w in 10.0 ** np.arange(-14, -2, 0.5):
        p = integrate((0.0, 0.0, 1.0), 2.0, float(w), 1.5)
        # The deviation from the straight line is first order in w, with constant v t^2 / 2.
        dev = math.hypot(p.x - straight.x, p.y - straight.y)
        assert dev == pytest.approx(2.0 * 1.5 ** 2 / 2 * w, rel=1e-3)


def test_sinc_series_branch_is_continuous():
    for u in (1e-3 * (1 - 1e-9), 1e-3 * (1 + 1e-9), 1e-8, -1e-5, 0.0):
        ref = math.sin(u) / u if u else 1.0
        assert sinc(u) == pytest.approx(ref, rel=1e-15, abs=1e-16)
    assert np.allclose(sinc(np.array([0.0, 1e-4, 0.5])), [1.0, math.sin(1e-4) / 1e-4,
                                                           math.sin(0.5) / 0.5], rtol=1e-15)


def fine_reference(pose, v, w, t, n=20000):
    """Integrate by RK4 on (x, y, yaw) with n sub-steps: an independent fine reference."""
    def f(s):
        return np.array([v * math.cos(s[2]), v * math.sin(s[2]), w])
    s = np.array(pose, dtype=float)
    h = t / n
    for _ in range(n):
        k1 = f(s)
        k2 = f(s + 0.5 * h * k1)
        k3 = f(s + 0.5 * h * k2)
        k4 = f(s + h * k3)
        s = s + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return s


def test_exact_equals_fine_reference_and_orders_of_accuracy():
    pose, v, w, t = (0.1, 0.2, -0.5), 1.0, 1.2, 2.0
    ref = fine_reference(pose, v, w, t)
    exact = integrate(pose, v, w, t)
    assert np.allclose(exact[:2], ref[:2], atol=1e-11)
    errors = {}
    for method in ('rk2', 'euler'):
        for n in (100, 200):
            p = pose
            for _ in range(n):
                p = integrate(p, v, w, t / n, method)
            errors[method, n] = math.hypot(p[0] - ref[0], p[1] - ref[1])
    # euler is first order (halving dt halves the error), rk2 second order (a quarter).
    assert errors['euler', 100] / errors['euler', 200] == pytest.approx(2.0, rel=0.05)
    assert errors['rk2', 100] / errors['rk2', 200] == pytest.approx(4.0, rel=0.05)


@pytest.mark.parametrize('method', METHODS)
def test_fleet_equals_loop(method):
    rng = np.random.default_rng(7)
    poses = rng.uniform(-5, 5, (200, 3))
    v = rng.uniform(-2, 2, 200)
    w = rng.uniform(-3, 3, 200)
    w[:20] = 0.0
    w[20:40] = 1e-12
    out = integrate(poses, v, w, 0.1, method)
    assert out.shape == (200, 3)
    for i in range(200):
        p = integrate(poses[i], float(v[i]), float(w[i]), 0.1, method)
        assert np.allclose(out[i], p, atol=1e-13, rtol=0)
    inplace = poses.copy()
    integrate_fleet(inplace, v, w, 0.1, method, out=inplace)
    assert np.array_equal(inplace, out)
    # One twist for the whole fleet, a step of its own per robot (negative ones too).
    dt = rng.uniform(-0.2, 0.2, 200)
    dt[:10] = 0.0
    out = integrate_fleet(poses, 0.7, 1e-6, dt, method)
    for i in range(200):
        p = integrate(poses[i], 0.7, 1e-6, float(dt[i]), method)
        assert np.allclose(out[i], p, atol=1e-13, rtol=0)
    assert np.array_equal(out[:10], integrate_fleet(poses[:10], 0.0, 0.0, 0.1, method))


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match='unknown integration method'):
        integrate((0, 0, 0), 1.0, 0.0, 0.1, 'rk4')
    with pytest.raises(ValueError, match='shape'):
        integrate(np.zeros((2, 2)), 1.0, 0.0, 0.1)


@settings(max_examples=80, deadline=None)
@given(finite, finite, yaws, finite, st.floats(-3, 3), st.floats(0, 5), st.floats(0, 5))
def test_exact_steps_compose(x, y, yaw, v, w, t1, t2):
    two = integrate(integrate((x, y, yaw), v, w, t1), v, w, t2)
    one = arc_pose((x, y, yaw), v, w, t1 + t2)
    assert math.hypot(two.x - one.x, two.y - one.y) < 1e-9
    assert abs(wrap_angle(two.yaw - one.yaw)) < 1e-9


@settings(max_examples=80, deadline=None)
@given(finite, finite, yaws, finite, st.floats(-3, 3), st.floats(0, 5))
def test_exact_runs_backwards_and_keeps_radius(x, y, yaw, v, w, t):
    p = integrate((x, y, yaw), v, w, t)
    back = integrate(p, v, w, -t)
    assert math.hypot(back.x - x, back.y - y) < 1e-9
    # Every pose stays at distance |v / w| from the instantaneous centre of rotation.
    if abs(w) > 1e-3:
        cx, cy = x - v / w * math.sin(yaw), y + v / w * math.cos(yaw)
        assert math.hypot(p.x - cx, p.y - cy) == pytest.approx(abs(v / w), abs=1e-8)
    else:
        assert math.hypot(p.x - x, p.y - y) <= abs(v) * t + 1e-12


@settings(max_examples=60, deadline=None)
@given(yaws, finite, st.floats(-3, 3), st.floats(0, 3), st.sampled_from(METHODS))
def test_motion_is_frame_invariant(alpha, v, w, t, method):
    # Rotating the start pose about the origin rotates the result by the same angle.
    start = (1.0, 2.0, 0.3)
    p = integrate(start, v, w, t, method)
    c, s = math.cos(alpha), math.sin(alpha)
    rot = (c * 1.0 - s * 2.0, s * 1.0 + c * 2.0, 0.3 + alpha)
    q = integrate(rot, v, w, t, method)
    assert q.x == pytest.approx(c * p.x - s * p.y, abs=1e-9)
    assert q.y == pytest.approx(s * p.x + c * p.y, abs=1e-9)
    assert abs(wrap_angle(q.yaw - p.yaw - alpha)) < 1e-9
