"""A tf peer that is NOT kin_ros code: plain rclpy and tf2_msgs, as tf2_ros Jazzy does it.

Not a test module. It imports nothing from kin_ros, so that the interop tests check kin_ros
against the wire format and QoS of tf2_ros, not against itself.

``python plain_tf_peer.py static N``
    one latched ``TFMessage`` on ``/tf_static`` holding N transforms ``peer_base -> peer_s<i>``
    at ``(i, 0.5 i, -0.25 i)`` m, yaw ``0.1 i`` rad (tf2_ros's StaticTransformBroadcaster:
    reliable, transient local, keep last 1), then stays up.
``python plain_tf_peer.py dynamic N --rate HZ``
    at HZ, one ``TFMessage`` on ``/tf`` holding the chain ``peer_base -> peer_d0 -> ... ->
    peer_d<N-1>``, each link at ``(0.1 (k+1), 0, 0)`` m with yaw ``0.01 k + 0.001 t`` rad at
    time t s since start, stamped now (tf2_ros's TransformBroadcaster: reliable, volatile,
    keep last 100).
``python plain_tf_peer.py listen``
    subscribe ``/tf`` and ``/tf_static`` with tf2_ros's TransformListener QoS (keep last 100;
    ``/tf_static`` transient local) and print one line per message: ``MSG <topic> <json>``,
    the json a list of ``[parent, child, sec, nanosec, tx, ty, tz, qx, qy, qz, qw]``.
"""

import argparse
import json
import math
import sys

from geometry_msgs.msg import TransformStamped
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile
from tf2_msgs.msg import TFMessage


def transform(parent: str, child: str, stamp, xyz, yaw: float) -> TransformStamped:
    """Return a TransformStamped of a translation and a rotation about z."""
    msg = TransformStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = parent
    msg.child_frame_id = child
    msg.transform.translation.x, msg.transform.translation.y, msg.transform.translation.z = xyz
    msg.transform.rotation.z = math.sin(yaw / 2)
    msg.transform.rotation.w = math.cos(yaw / 2)
    return msg


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument('mode', choices=['static', 'dynamic', 'listen'])
    parser.add_argument('count', nargs='?', type=int, default=3)
    parser.add_argument('--rate', type=float, default=20.0)
    a = parser.parse_args()
    rclpy.init()
    node = rclpy.create_node(f'plain_tf_peer_{a.mode}')
    if a.mode == 'static':
        pub = node.create_publisher(TFMessage, '/tf_static', QoSProfile(
            depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
            history=HistoryPolicy.KEEP_LAST))
        stamp = node.get_clock().now().to_msg()
        pub.publish(TFMessage(transforms=[
            transform('peer_base', f'peer_s{i}', stamp, (float(i), 0.5 * i, -0.25 * i), 0.1 * i)
            for i in range(a.count)]))
        print(f'published {a.count} static transforms', flush=True)
    elif a.mode == 'dynamic':
        pub = node.create_publisher(TFMessage, '/tf', QoSProfile(depth=100))
        start = node.get_clock().now()

        def tick() -> None:
            now = node.get_clock().now()
            t = (now - start).nanoseconds * 1e-9
            stamp = now.to_msg()
            frames = ['peer_base'] + [f'peer_d{k}' for k in range(a.count)]
            pub.publish(TFMessage(transforms=[
                transform(frames[k], frames[k + 1], stamp, (0.1 * (k + 1), 0.0, 0.0),
                          0.01 * k + 0.001 * t)
                for k in range(a.count)]))
        node.create_timer(1.0 / a.rate, tick)
        print('publishing', flush=True)
    else:
        def printer(topic: str):
            def callback(msg: TFMessage) -> None:
                rows = [[t.header.frame_id, t.child_frame_id, t.header.stamp.sec,
                         t.header.stamp.nanosec, t.transform.translation.x,
                         t.transform.translation.y, t.transform.translation.z,
                         t.transform.rotation.x, t.transform.rotation.y,
                         t.transform.rotation.z, t.transform.rotation.w]
                        for t in msg.transforms]
                print(f'MSG {topic} {json.dumps(rows)}', flush=True)
            return callback
        node.create_subscription(TFMessage, '/tf', printer('/tf'), QoSProfile(
            depth=100, durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST))
        node.create_subscription(TFMessage, '/tf_static', printer('/tf_static'), QoSProfile(
            depth=100, durability=DurabilityPolicy.TRANSIENT_LOCAL,
            history=HistoryPolicy.KEEP_LAST))
        print('listening', flush=True)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
