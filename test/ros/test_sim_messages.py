"""The simulators' in-place message refills equal freshly built messages."""

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from kin_ros.ros.conversions import (
    covariance_from_diagonal,
    joint_state_msg,
    odometry_msg,
    pose2d_to_transform,
    to_transform_stamped,
    update_joint_state,
    update_odometry,
    update_pose2d_transform,
)

coords = st.floats(-1e6, 1e6, allow_nan=False)
yaws = st.floats(-math.pi, math.pi, allow_nan=False)
stamps = st.integers(0, 2 ** 62)
COV = covariance_from_diagonal([0.1, 0.2, 0.3, 0.4, 0.5, 0.6])


@settings(max_examples=200, deadline=None)
@given(stamps, coords, coords, yaws, coords, coords, stamps, coords, coords, yaws)
def test_refilled_messages_equal_new_ones(t0, x0, y0, yaw0, v, w, t1, x1, y1, yaw1):
    odom = odometry_msg(t0, 'odom', 'base_link', (x0, y0, yaw0), 0.5, -0.5, COV, COV)
    tf = to_transform_stamped(pose2d_to_transform(x0, y0, yaw0), 'odom', 'base_link', t0)
    joints = joint_state_msg(t0, ['l', 'r'], [0.1, 0.2], [1.0, 2.0])
    # Refilled with other values, each is exactly what the builder makes of those values.
    assert update_odometry(odom, t1, (x1, y1, yaw1), v, w) == odometry_msg(
        t1, 'odom', 'base_link', (x1, y1, yaw1), v, w, COV, COV)
    assert update_pose2d_transform(tf, t1, (x1, y1, yaw1)) == to_transform_stamped(
        pose2d_to_transform(x1, y1, yaw1), 'odom', 'base_link', t1)
    assert update_joint_state(joints, t1, (x1, y1), (v, w)) == joint_state_msg(
        t1, ['l', 'r'], [x1, y1], [v, w])
