"""Export our transform topics as ordinary tf (``kin_ros bag export-tf2 IN OUT``).

``/kin/tf`` and ``/kin/tf_static`` (one ``geometry_msgs/TransformStamped`` per message) become
``tf2_msgs/msg/TFMessage`` on ``/tf`` and ``/tf_static``, so rosbag2 and rviz2 on a full ROS
install play them back as tf. Each ``/tf`` message carries one transform; each ``/tf_static``
message carries every static transform seen so far (latest per child frame), as tf2's
``StaticTransformBroadcaster`` publishes, because ``/tf_static`` is transient-local with depth 1.
QoS offers are tf2's: ``/tf`` reliable, volatile, keep-last 100; ``/tf_static`` reliable,
transient-local, keep-last 1. Other topics are copied unchanged.

tf2_msgs is not installed here, so ``TFMessage`` is encoded by hand (little-endian CDR, XCDR1
encapsulation ``00 01 00 00``): ``uint32`` count, then per transform ``int32 sec``,
``uint32 nanosec``, ``string frame_id``, ``string child_frame_id`` and seven ``float64``
(translation x y z, rotation x y z w) aligned to 8 bytes from the start of the payload.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import os
from pathlib import Path
import struct
from typing import Iterable

from kin_ros.bag.qos_yaml import INFINITE, parse_qos_profiles
from kin_ros.bag.reader import iter_records
from kin_ros.bag.writer import BagWriter
from kin_ros.interfaces.definitions import schema_for
from kin_ros.interfaces.topics import (
    LEGACY_TF_STATIC_TOPIC,
    LEGACY_TF_TOPIC,
    TF_DEPTH,
    TF_STATIC_BROADCASTER_DEPTH,
)

TF_MESSAGE = 'tf2_msgs/msg/TFMessage'
TRANSFORM_STAMPED = 'geometry_msgs/msg/TransformStamped'
CDR_LE_HEADER = b'\x00\x01\x00\x00'


def _profile(depth: int, durability: str) -> dict:
    return {'history': 'keep_last', 'depth': depth, 'reliability': 'reliable',
            'durability': durability, 'deadline': dict(INFINITE), 'lifespan': dict(INFINITE),
            'liveliness': 'automatic', 'liveliness_lease_duration': dict(INFINITE),
            'avoid_ros_namespace_conventions': False}


TF_PROFILE = _profile(TF_DEPTH, 'volatile')
TF_STATIC_PROFILE = _profile(TF_STATIC_BROADCASTER_DEPTH, 'transient_local')


class _CdrWriter:
    """Little-endian CDR with alignment counted from the end of the 4-byte encapsulation."""

    def __init__(self):
        self.buf = bytearray(CDR_LE_HEADER)

    def _align(self, n: int) -> None:
        self.buf.extend(b'\0' * (-(len(self.buf) - 4) % n))

    def uint32(self, value: int) -> None:
        self._align(4)
        self.buf += struct.pack('<I', value)

    def int32(self, value: int) -> None:
        self._align(4)
        self.buf += struct.pack('<i', value)

    def string(self, value: str) -> None:
        data = value.encode('utf-8') + b'\0'
        self.uint32(len(data))
        self.buf += data

    def float64s(self, *values: float) -> None:
        self._align(8)
        self.buf += struct.pack(f'<{len(values)}d', *values)


def encode_tf_message(transforms: Iterable) -> bytes:
    """Return the CDR bytes of a ``tf2_msgs/TFMessage`` holding these ``TransformStamped``."""
    items = list(transforms)
    w = _CdrWriter()
    w.uint32(len(items))
    for ts in items:
        w.int32(int(ts.header.stamp.sec))
        w.uint32(int(ts.header.stamp.nanosec))
        w.string(ts.header.frame_id)
        w.string(ts.child_frame_id)
        t, q = ts.transform.translation, ts.transform.rotation
        w.float64s(t.x, t.y, t.z, q.x, q.y, q.z, q.w)
    return bytes(w.buf)


@dataclass
class ExportReport:
    """Messages written per output topic."""

    output: Path
    messages: dict[str, int] = field(default_factory=dict)
    skipped: int = 0   # transforms whose bytes do not decode (damaged), not written


def export_tf2(src: str | os.PathLike, dst: str | os.PathLike, *,
               tf_topic: str = LEGACY_TF_TOPIC, tf_static_topic: str = LEGACY_TF_STATIC_TOPIC,
               keep_source_topics: bool = False, compression: str = 'zstd') -> ExportReport:
    """Write ``src`` to ``dst`` with our transform topics as ``/tf`` and ``/tf_static``."""
    from geometry_msgs.msg import TransformStamped
    from rclpy.serialization import deserialize_message

    report = ExportReport(output=Path(dst))
    tf_schema = schema_for(TF_MESSAGE)
    writer = BagWriter(dst, compression=compression)
    statics: dict[str, object] = {}
    try:
        for topic, data, log_time, publish_time, channel, schema in iter_records(src, raw=True):
            is_tf = topic in (tf_topic, tf_static_topic) and schema is not None and (
                schema.name == TRANSFORM_STAMPED)
            if is_tf:
                static = topic == tf_static_topic
                out = '/tf_static' if static else '/tf'
                writer.add_topic(out, TF_MESSAGE,
                                 [TF_STATIC_PROFILE if static else TF_PROFILE],
                                 tf_schema.type_hash)
                try:
                    msg = deserialize_message(data, TransformStamped)
                except Exception:  # noqa: BLE001 - damaged bytes (a file without chunk CRCs)
                    report.skipped += 1
                    continue
                if static:
                    statics[msg.child_frame_id] = msg
                    encoded = encode_tf_message(statics.values())
                else:
                    encoded = encode_tf_message([msg])
                writer.write(out, encoded, log_time, publish_time)
                report.messages[out] = report.messages.get(out, 0) + 1
                if not keep_source_topics:
                    continue
            _copy(writer, topic, channel, schema)
            writer.write(topic, data, log_time, publish_time)
            report.messages[topic] = report.messages.get(topic, 0) + 1
    finally:
        writer.close()
    return report


def _copy(writer: BagWriter, topic: str, channel, schema) -> None:
    try:
        profiles = parse_qos_profiles(channel.metadata.get('offered_qos_profiles'))
    except ValueError:
        profiles = []
    if schema is None:   # a channel without a schema: copied as it is
        writer.add_topic(topic, 'unknown', profiles, channel.metadata.get('topic_type_hash'),
                         schema_name='unknown', schema_encoding='', schema_data=b'',
                         message_encoding=channel.message_encoding,
                         metadata=dict(channel.metadata))
        return
    writer.add_topic(topic, schema.name, profiles, channel.metadata.get('topic_type_hash'),
                     schema_name=schema.name, schema_encoding=schema.encoding,
                     schema_data=schema.data, message_encoding=channel.message_encoding,
                     metadata=dict(channel.metadata))
