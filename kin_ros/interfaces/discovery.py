"""Topic discovery: poll a node's graph for the wanted topics that have publishers.

Written once for the recorder and the Foxglove bridge. It takes any object with rclpy
``Node``'s graph methods (``get_topic_names_and_types``, ``get_publishers_info_by_topic``,
``count_publishers``) and imports no rclpy itself.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Collection

from kin_ros.interfaces.qos import offers_of

__all__ = ['TopicOffer', 'GraphChange', 'TopicDiscovery']


@dataclass(frozen=True)
class TopicOffer:
    """A topic of the graph with at least one publisher: its types and publishers' infos."""

    name: str
    types: tuple[str, ...]
    publishers: tuple[Any, ...]

    @property
    def offers(self) -> list[Any]:
        """Return the publishers' offered QoS profiles."""
        return offers_of(self.publishers)

    @property
    def type_hash(self) -> str | None:
        """Return the first publisher's ``RIHS01_...`` type hash, or None without one."""
        text = str(getattr(self.publishers[0], 'topic_type_hash', '') or '')
        return text if text.startswith('RIHS') else None


@dataclass(frozen=True)
class GraphChange:
    """One poll: new topics with publishers, and held topics that lost all of them."""

    offers: list[TopicOffer]
    lost: list[str]


class TopicDiscovery:
    """Poll ``node``'s graph for topics ``accepts`` selects (absolute names)."""

    def __init__(self, node: Any, accepts: Callable[[str], bool]):
        """Discover through ``node`` (an rclpy ``Node`` or anything with its graph methods)."""
        self.node = node
        self.accepts = accepts

    def poll(self, held: Collection[str] = (), *, report_lost: bool = False) -> GraphChange:
        """Return the accepted topics not in ``held`` that have a publisher, in graph order.

        With ``report_lost``, also the topics of ``held`` that are gone from the graph or have
        no publisher any more (a topic ``held`` by the caller is never offered again).
        """
        present: dict[str, tuple[str, ...]] = {}
        for topic, types in self.node.get_topic_names_and_types():
            if self.accepts(topic):
                present[topic] = tuple(types)
        lost = []
        if report_lost:
            lost = [t for t in held
                    if t not in present or self.node.count_publishers(t) == 0]
        offers = []
        for topic, types in present.items():
            if topic in held:
                continue
            infos = self.node.get_publishers_info_by_topic(topic)
            if infos:
                offers.append(TopicOffer(topic, types, tuple(infos)))
        return GraphChange(offers, lost)
