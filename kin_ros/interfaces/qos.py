"""QoS adaptation: the subscription QoS that matches every publisher's offer.

Written once for the recorder, the Foxglove bridge and ``kin_ros topic echo``, as rosbag2's
``adapt_request_to_offers`` and ros2cli's QoS auto-detection do it: reliable only if every
publisher offers reliable (a best-effort request matches both), transient local only if every
publisher is transient local (so latched messages arrive; a volatile request matches both).
rclpy is imported when a profile is built, not when this module is imported.
"""

from __future__ import annotations

import copy
from typing import Any, Iterable

__all__ = ['offers_of', 'adapt_to_offers']


def offers_of(publishers: Iterable[Any]) -> list[Any]:
    """Return the offered QoS profiles of publishers' endpoint infos (or of profiles)."""
    return [getattr(p, 'qos_profile', p) for p in publishers]


def adapt_to_offers(publishers: Iterable[Any], base: Any = None, *, depth: int | None = None,
                    latched_depth: int | None = None) -> Any:
    """Return an rclpy ``QoSProfile`` that matches every offer, or None without an offer.

    ``publishers`` are ``TopicEndpointInfo`` (``get_publishers_info_by_topic``) or offered
    ``QoSProfile``s. The result is a copy of ``base`` (default: keep-last ``depth``) with the
    reliability and durability adapted; ``depth`` (messages) replaces the base's, and
    ``latched_depth`` replaces it again when the adapted profile is transient local.
    """
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    offers = offers_of(publishers)
    if not offers:
        return None
    reliable = all(o.reliability == ReliabilityPolicy.RELIABLE for o in offers)
    latched = all(o.durability == DurabilityPolicy.TRANSIENT_LOCAL for o in offers)
    if base is None:
        profile = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth or 10)
    else:
        profile = copy.copy(base)   # rclpy's presets are shared objects
        if depth is not None:
            profile.depth = depth
    if latched and latched_depth is not None:
        profile.depth = latched_depth
    profile.reliability = (ReliabilityPolicy.RELIABLE if reliable
                           else ReliabilityPolicy.BEST_EFFORT)
    profile.durability = (DurabilityPolicy.TRANSIENT_LOCAL if latched
                          else DurabilityPolicy.VOLATILE)
    return profile
