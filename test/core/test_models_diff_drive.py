"""DiffDrive and SkidSteer: the worked example (R = 0.05 m, L = 0.15 m) and closed forms."""

import math

from hypothesis import given, settings
from hypothesis import strategies as st
import pytest

from kin_ros.models import DiffDrive, SkidSteer, integrate

speeds = st.floats(-20.0, 20.0, allow_nan=False)


def test_worked_example_wheel_speeds():
    # R = 0.05 m, L = 0.15 m, v = 0.1 m/s, w = 0.05 rad/s -> 2.075 and 1.925 rad/s.
    model = DiffDrive(wheel_radius=0.05, wheel_separation=0.15)
    wheels = model.inverse(0.1, 0.05)
    assert wheels.right == pytest.approx(2.075, abs=1e-12)
    assert wheels.left == pytest.approx(1.925, abs=1e-12)
    left, right = wheels                      # joint order: left, then right
    assert (left, right) == (wheels.left, wheels.right)
    v, w = model.forward(left=1.925, right=2.075)
    assert v == pytest.approx(0.1, abs=1e-12)
    assert w == pytest.approx(0.05, abs=1e-12)


def test_straight_and_turn_in_place():
    model = DiffDrive(0.1, 0.5)
    assert model.forward(left=3.0, right=3.0) == (pytest.approx(0.3), 0.0)
    v, w = model.forward(left=-2.0, right=2.0)
    assert v == 0.0
    assert w == pytest.approx(2 * 0.1 * 2.0 / 0.5)


def test_wheel_speeds_drive_the_circle_they_promise():
    # Wheels at (wR, wL): the robot circles with radius L/2 (wR + wL)/(wR - wL).
    model = DiffDrive(0.05, 0.15)
    v, w = model.forward(left=1.925, right=2.075)
    radius = 0.15 / 2 * (2.075 + 1.925) / (2.075 - 1.925)
    p = integrate((0.0, 0.0, 0.0), v, w, math.pi / w)  # half a turn
    assert p.y == pytest.approx(2 * radius, rel=1e-12)
    assert abs(p.x) < 1e-12


def test_skid_steer_effective_track():
    plain = DiffDrive(0.1, 0.4)
    wheels = {'left': 1.0, 'right': 5.0}
    assert SkidSteer(0.1, 0.4).forward(**wheels) == plain.forward(**wheels)
    skid = SkidSteer(0.1, 0.4, wheel_separation_multiplier=2.0)
    assert skid.effective_separation == pytest.approx(0.8)
    assert skid.forward(**wheels).w == pytest.approx(plain.forward(**wheels).w / 2)
    assert skid.forward(**wheels).v == plain.forward(**wheels).v
    # To turn as fast, a skid-steer robot needs a larger wheel-speed difference.
    l_skid, r_skid = skid.inverse(0.0, 1.0)
    l_plain, r_plain = plain.inverse(0.0, 1.0)
    assert r_skid - l_skid == pytest.approx(2 * (r_plain - l_plain))


@pytest.mark.parametrize('bad', [0.0, -0.1, math.nan, math.inf])
def test_invalid_geometry_is_refused(bad):
    with pytest.raises(ValueError, match='wheel_radius'):
        DiffDrive(bad, 0.2)
    with pytest.raises(ValueError, match='wheel_separation'):
        DiffDrive(0.1, bad)


@settings(max_examples=100, deadline=None)
@given(speeds, speeds, st.floats(0.01, 1.0), st.floats(0.05, 2.0), st.floats(1.0, 3.0))
def test_forward_inverse_round_trip(v, w, r, sep, mult):
    for model in (DiffDrive(r, sep), SkidSteer(r, sep, mult)):
        left, right = model.inverse(v, w)
        v2, w2 = model.forward(**model.inverse(v, w)._asdict())
        assert v2 == pytest.approx(v, abs=1e-9)
        assert w2 == pytest.approx(w, abs=1e-9)
        # Each wheel's rim speed is the body speed at its side: v -+ w L_eff / 2.
        assert right * r == pytest.approx(v + w * model.effective_separation / 2, abs=1e-9)
        assert left * r == pytest.approx(v - w * model.effective_separation / 2, abs=1e-9)


def test_forward_takes_wheels_by_name_only():
    with pytest.raises(TypeError):
        DiffDrive(0.05, 0.15).forward(2.075, 1.925)  # positional: which one is left?
