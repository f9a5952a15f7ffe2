"""Publish a synthetic circular drive for recording tests (and the golden recording).

The robot drives a circle of radius R (metres) counter-clockwise at yaw rate OMEGA (rad/s),
starting at the odom origin facing +x: at time t since the first message,
``x = R sin(OMEGA t)``, ``y = R (1 - cos(OMEGA t))``, ``yaw = OMEGA t``, ``v = R OMEGA``.

Topics: ``/odom`` (nav_msgs/Odometry, odom -> base_link), ``/tf`` (the same pose, one
transform per tf2_msgs/TFMessage), ``/tf_static`` (transient local, depth 1: one TFMessage with
base_link -> laser at x 0.3 and base_link -> imu at z 0.1, published once at start), as tf2_ros
publishes them. ``--legacy-topics`` publishes the transforms as kin_ros did before it moved to
/tf (the golden recording): one TransformStamped per message on ``/kin/tf`` and
``/kin/tf_static``. ``pose.covariance[0]`` carries the message index, so a recording can be
checked for loss.

    python drive_publisher.py [--rate 50] [--count 0] [--stamp-base NS] [--wait-subscribers N]
        [--late-topic-after S] [--legacy-topics]
"""

import argparse
import math
import os
import sys
import time

from geometry_msgs.msg import TransformStamped
from nav_msgs.msg import Odometry
import rclpy
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

RADIUS = 2.0
OMEGA = 0.5
STATIC = (('laser', (0.3, 0.0, 0.0)), ('imu', (0.0, 0.0, 0.1)))


def pose_at(t: float) -> tuple[float, float, float]:
    """Return (x, y, yaw) of the circle at ``t`` seconds (metres, radians)."""
    return RADIUS * math.sin(OMEGA * t), RADIUS * (1 - math.cos(OMEGA * t)), OMEGA * t


def _stamp(msg, t_ns: int) -> None:
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(t_ns), 10**9)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument('--rate', type=float, default=50.0)
    parser.add_argument('--count', type=int, default=0, help='0: until interrupted')
    parser.add_argument('--stamp-base', type=int, default=0,
                        help='header stamp of message 0 in ns (0: the wall clock)')
    parser.add_argument('--wait-subscribers', type=int, default=0)
    parser.add_argument('--late-topic-after', type=float, default=0.0)
    parser.add_argument('--legacy-topics', action='store_true',
                        help='/kin/tf and /kin/tf_static, one TransformStamped per message')
    ns = parser.parse_args()
    rclpy.init()
    node = rclpy.create_node('drive_publisher')
    odom_pub = node.create_publisher(Odometry, '/odom', 10)
    if ns.legacy_topics:
        tf_type, tf_topic, static_topic, static_depth = (
            TransformStamped, '/kin/tf', '/kin/tf_static', 1000)
    else:
        tf_type, tf_topic, static_topic, static_depth = TFMessage, '/tf', '/tf_static', 1
    tf_pub = node.create_publisher(tf_type, tf_topic, 100)
    static_pub = node.create_publisher(tf_type, static_topic, QoSProfile(
        depth=static_depth, reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL))
    pubs = (odom_pub, tf_pub, static_pub)
    try:
        if ns.wait_subscribers:
            while rclpy.ok() and min(p.get_subscription_count() for p in pubs) < (
                    ns.wait_subscribers):
                rclpy.spin_once(node, timeout_sec=0.05)
            time.sleep(0.3)  # let the matched readers finish their handshake
        base = ns.stamp_base or time.time_ns()
        statics = []
        for child, xyz in STATIC:
            ts = TransformStamped()
            _stamp(ts, base)
            ts.header.frame_id, ts.child_frame_id = 'base_link', child
            ts.transform.translation.x, ts.transform.translation.y, ts.transform.translation.z = (
                xyz)
            ts.transform.rotation.w = 1.0
            statics.append(ts)
        for ts in statics if ns.legacy_topics else [TFMessage(transforms=statics)]:
            static_pub.publish(ts)
        print('drive_publisher: started', flush=True)
        base = ns.stamp_base or time.time_ns()
        late_pub = None
        period = 1.0 / ns.rate
        start = time.monotonic()
        i = 0
        while rclpy.ok() and (ns.count == 0 or i < ns.count):
            due = start + i * period
            delay = due - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            if ns.stamp_base:
                t_ns = base + round(i * period * 1e9)
            else:
                t_ns = base if i == 0 else time.time_ns()
            t = (t_ns - base) / 1e9
            x, y, yaw = pose_at(t)
            odom = Odometry()
            _stamp(odom, t_ns)
            odom.header.frame_id, odom.child_frame_id = 'odom', 'base_link'
            odom.pose.pose.position.x, odom.pose.pose.position.y = x, y
            odom.pose.pose.orientation.z = math.sin(yaw / 2)
            odom.pose.pose.orientation.w = math.cos(yaw / 2)
            odom.pose.covariance[0] = float(i)
            odom.twist.twist.linear.x, odom.twist.twist.angular.z = RADIUS * OMEGA, OMEGA
            tf = TransformStamped()
            _stamp(tf, t_ns)
            tf.header.frame_id, tf.child_frame_id = 'odom', 'base_link'
            tf.transform.translation.x, tf.transform.translation.y = x, y
            tf.transform.rotation = odom.pose.pose.orientation
            odom_pub.publish(odom)
            tf_pub.publish(tf if ns.legacy_topics else TFMessage(transforms=[tf]))
            if ns.late_topic_after and late_pub is None and t >= ns.late_topic_after:
                late_pub = node.create_publisher(String, '/late_chatter', 10)
            if late_pub is not None:
                late_pub.publish(String(data=f'late {i}'))
            i += 1
        if ns.count:
            # Give reliable readers time to take the last samples before the writer goes.
            for p in pubs:
                p.wait_for_all_acked(Duration(seconds=2.0))
        print(f'drive_publisher: published {i}', flush=True)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.path.insert(0, os.path.dirname(__file__))
    main()
