"""QoS profiles as rosbag2 Jazzy writes them (``offered_qos_profiles``, metadata version 9).

A profile is a dict with rosbag2's keys in rosbag2's order: ``history``, ``depth``,
``reliability``, ``durability``, ``deadline`` {sec, nsec}, ``lifespan`` {sec, nsec},
``liveliness``, ``liveliness_lease_duration`` {sec, nsec}, ``avoid_ros_namespace_conventions``.
Version 9 writes the policies as strings (``keep_last``, ``reliable``, ``transient_local``,
``automatic``, ``unknown`` ...); older bags wrote integers, which ``parse_qos_profiles`` accepts.
The MCAP channel metadata ``offered_qos_profiles`` holds the list as a YAML string
(``dump_qos_profiles``); ``metadata.yaml`` holds it as a YAML sequence.

rclpy is imported only by the functions that build or read an rclpy ``QoSProfile``.
"""

from __future__ import annotations

from typing import Any

import yaml

QOS_KEYS = ('history', 'depth', 'reliability', 'durability', 'deadline', 'lifespan',
            'liveliness', 'liveliness_lease_duration', 'avoid_ros_namespace_conventions')
_DURATION_KEYS = ('deadline', 'lifespan', 'liveliness_lease_duration')
_NS_PER_S = 1_000_000_000
#: RMW_DURATION_INFINITE as rosbag2 writes it.
INFINITE = {'sec': 9223372036, 'nsec': 854775807}

# rmw_qos_*_policy_to_str names by the rmw enum value (rclpy uses the same values).
_HISTORY = {0: 'system_default', 1: 'keep_last', 2: 'keep_all', 3: 'unknown'}
_RELIABILITY = {0: 'system_default', 1: 'reliable', 2: 'best_effort', 3: 'unknown',
                4: 'best_available'}
_DURABILITY = {0: 'system_default', 1: 'transient_local', 2: 'volatile', 3: 'unknown',
               4: 'best_available'}
_LIVELINESS = {0: 'system_default', 1: 'automatic', 2: 'manual_by_node', 3: 'manual_by_topic',
               4: 'unknown', 5: 'best_available'}
_ENUMS = {'history': _HISTORY, 'reliability': _RELIABILITY, 'durability': _DURABILITY,
          'liveliness': _LIVELINESS}


def duration_to_dict(nanoseconds: int) -> dict[str, int]:
    """Return ``{sec, nsec}`` of a duration in integer nanoseconds (rmw_time_t)."""
    return {'sec': int(nanoseconds) // _NS_PER_S, 'nsec': int(nanoseconds) % _NS_PER_S}


def duration_from_dict(d: dict) -> int:
    """Return integer nanoseconds of ``{sec, nsec}`` (Foxy's infinities map to infinite)."""
    sec, nsec = int(d.get('sec', 0)), int(d.get('nsec', 0))
    if (sec, nsec) in ((0x7FFFFFFF, 0xFFFFFFFF), (0x7FFFFFFF, 0x7FFFFFFF)):
        sec, nsec = INFINITE['sec'], INFINITE['nsec']
    total = sec * _NS_PER_S + nsec
    return min(total, 0x7FFFFFFFFFFFFFFF)


def qos_to_dict(profile: Any) -> dict[str, Any]:
    """Return the rosbag2 v9 dict of an rclpy ``QoSProfile`` (string enums)."""
    return {
        'history': _HISTORY.get(int(profile.history), 'unknown'),
        'depth': int(profile.depth),
        'reliability': _RELIABILITY.get(int(profile.reliability), 'unknown'),
        'durability': _DURABILITY.get(int(profile.durability), 'unknown'),
        'deadline': duration_to_dict(profile.deadline.nanoseconds),
        'lifespan': duration_to_dict(profile.lifespan.nanoseconds),
        'liveliness': _LIVELINESS.get(int(profile.liveliness), 'unknown'),
        'liveliness_lease_duration': duration_to_dict(
            profile.liveliness_lease_duration.nanoseconds),
        'avoid_ros_namespace_conventions': bool(profile.avoid_ros_namespace_conventions),
    }


def _scalar(value: Any) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    return str(value)


def dump_qos_profiles(profiles: list[dict[str, Any]], indent: int = 0) -> str:
    """Return the YAML text yaml-cpp's ``YAML::Dump`` gives for a list of profiles.

    This is the value of the channel metadata ``offered_qos_profiles`` (no final newline);
    ``[]`` for an empty list.
    """
    if not profiles:
        return '[]'
    pad = ' ' * indent
    lines = []
    for profile in profiles:
        first = True
        for key in QOS_KEYS:
            value = profile[key]
            lead = pad + ('- ' if first else '  ')
            first = False
            if isinstance(value, dict):
                lines.append(f'{lead}{key}:')
                lines.append(f'{pad}    sec: {int(value["sec"])}')
                lines.append(f'{pad}    nsec: {int(value["nsec"])}')
            else:
                lines.append(f'{lead}{key}: {_scalar(value)}')
    return '\n'.join(lines)


def normalize_profile(raw: dict) -> dict[str, Any]:
    """Return a v9 profile dict (string enums) from a v9 or older (integer enums) mapping."""
    out: dict[str, Any] = {}
    for key in QOS_KEYS:
        value = raw.get(key)
        if key in _ENUMS:
            if isinstance(value, int) and not isinstance(value, bool):
                value = _ENUMS[key].get(value, 'unknown')
            value = str(value) if value is not None else 'system_default'
        elif key in _DURATION_KEYS:
            value = value if isinstance(value, dict) else {'sec': 0, 'nsec': 0}
            value = duration_to_dict(duration_from_dict(value))
        elif key == 'depth':
            value = int(value or 0)
        else:
            value = bool(value)
        out[key] = value
    return out


def parse_qos_profiles(text: str | list | None) -> list[dict[str, Any]]:
    """Parse ``offered_qos_profiles`` (YAML text or an already parsed list) into v9 dicts."""
    if text is None or text == '':
        return []
    data = yaml.safe_load(text) if isinstance(text, str) else text
    if not data:
        return []
    if not isinstance(data, list) or not all(isinstance(p, dict) for p in data):
        raise ValueError('offered_qos_profiles is not a YAML list of QoS mappings')
    return [normalize_profile(p) for p in data]


def _effectively_same(a: dict, b: dict) -> bool:
    keys = ('reliability', 'durability', 'deadline', 'liveliness', 'liveliness_lease_duration')
    return all(a[k] == b[k] for k in keys)


def replay_profile(profiles: list[dict[str, Any]], message_count: int = 0,
                   default_depth: int = 10) -> dict[str, Any]:
    """Choose the profile to publish a recorded topic with, as rosbag2 play adapts offers.

    All recorded offers alike (except history and lifespan): that offer with keep-last history.
    Mixed or none: reliable, volatile. The depth is ``default_depth``, but a transient-local
    topic keeps every recorded message (up to ``message_count``), so that a late joiner receives
    all static transforms (one message per broadcaster on ``/tf_static``, one per transform on
    an old recording's ``/kin/tf_static``).
    """
    base = {'history': 'keep_last', 'depth': default_depth, 'reliability': 'reliable',
            'durability': 'volatile', 'deadline': {'sec': 0, 'nsec': 0},
            'lifespan': {'sec': 0, 'nsec': 0}, 'liveliness': 'system_default',
            'liveliness_lease_duration': {'sec': 0, 'nsec': 0},
            'avoid_ros_namespace_conventions': False}
    if profiles and all(_effectively_same(profiles[0], p) for p in profiles[1:]):
        base = dict(profiles[0])
        base['history'] = 'keep_last'
        base['depth'] = default_depth
    for key in ('reliability', 'durability', 'liveliness'):
        if base[key] in ('unknown', 'best_available'):
            base[key] = 'system_default'
    if base['durability'] == 'transient_local':
        base['depth'] = max(default_depth, min(int(message_count), 100_000))
    return base


def profile_to_qos(profile: dict[str, Any]):
    """Return the rclpy ``QoSProfile`` of a v9 profile dict."""
    from rclpy.duration import Duration
    from rclpy.qos import (
        DurabilityPolicy,
        HistoryPolicy,
        LivelinessPolicy,
        QoSProfile,
        ReliabilityPolicy,
    )

    def enum(cls, table, name):
        inverse = {v: k for k, v in table.items()}
        value = inverse.get(name, 0)
        try:
            return cls(value)
        except ValueError:
            return cls(0)

    history = enum(HistoryPolicy, _HISTORY, profile['history'])
    if history not in (HistoryPolicy.KEEP_LAST, HistoryPolicy.KEEP_ALL):
        history = HistoryPolicy.KEEP_LAST
    return QoSProfile(
        history=history,
        depth=max(1, int(profile['depth'])),
        reliability=enum(ReliabilityPolicy, _RELIABILITY, profile['reliability']),
        durability=enum(DurabilityPolicy, _DURABILITY, profile['durability']),
        deadline=Duration(nanoseconds=duration_from_dict(profile['deadline'])),
        lifespan=Duration(nanoseconds=duration_from_dict(profile['lifespan'])),
        liveliness=enum(LivelinessPolicy, _LIVELINESS, profile['liveliness']),
        liveliness_lease_duration=Duration(
            nanoseconds=duration_from_dict(profile['liveliness_lease_duration'])),
        avoid_ros_namespace_conventions=bool(profile['avoid_ros_namespace_conventions']),
    )
