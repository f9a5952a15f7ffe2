"""Which recorded topics a replay plays, and under which names (``ros2 bag play``'s rules).

Names are matched as rosbag2 matches them (exactly), or with a leading ``/`` added or left out;
``--topics`` and ``--regex`` select, ``--exclude-topics`` and ``--exclude-regex`` remove,
``--remap`` renames. A ``--topics`` or ``--remap`` name that matches nothing is an error.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import re
from typing import Iterable

__all__ = ['SelectionError', 'TopicSelection', 'match_topic', 'select_topics']


class SelectionError(ValueError):
    """A ``--topics`` or ``--remap`` name matches no recorded topic (one line)."""


@dataclass(frozen=True)
class TopicSelection:
    """The topic options of a replay: names as given on the command line."""

    #: Play only these (and what ``regex`` finds); empty with no ``regex``: every topic.
    topics: tuple[str, ...] = ()
    #: Also play the topics this regular expression finds (re.search), as ``ros2 bag play -e``.
    regex: str | None = None
    #: Never play the topics this regular expression finds.
    exclude_regex: str | None = None
    #: Never play these (a name that matches nothing is ignored).
    exclude_topics: tuple[str, ...] = ()
    #: Recorded name -> the name to publish it under.
    remap: dict[str, str] = field(default_factory=dict)


def match_topic(name: str, recorded: Iterable[str]) -> str | None:
    """Return the recorded topic that ``name`` names, or None.

    rosbag2 matches recorded names exactly (``ros2 bag play --topics``); a name also matches
    its spelling with a leading ``/`` added or removed (``odom`` and ``/odom``), the exact
    spelling first.
    """
    recorded = set(recorded)
    if name in recorded:
        return name
    other = name[1:] if name.startswith('/') else '/' + name
    return other if other in recorded else None


def select_topics(selection: TopicSelection, recorded: Iterable[str], path: object = 'bag'
                  ) -> tuple[set[str] | None, dict[str, str]]:
    """Return (recorded topics to play or None for all, recorded name -> output name).

    ``SelectionError`` names every ``--topics`` or ``--remap`` name that matches nothing in
    the recording at ``path``, and lists its topics.
    """
    recorded = sorted(recorded)
    regex, exclude = selection.regex, selection.exclude_regex
    wanted = None
    unknown = []
    if selection.topics or regex:
        wanted = {t for t in recorded if regex and re.search(regex, t)}
        for name in selection.topics:
            hit = match_topic(name, recorded)
            if hit is None:
                unknown.append(f'--topics {name}')
            else:
                wanted.add(hit)
    excluded = {match_topic(name, recorded) for name in selection.exclude_topics} | {
        t for t in recorded if exclude and re.search(exclude, t)}
    if excluded - {None}:
        wanted = (set(recorded) if wanted is None else wanted) - excluded
    remap = {}
    for src, dst in selection.remap.items():
        hit = match_topic(src, recorded)
        if hit is None:
            unknown.append(f'--remap {src}:={dst}')
        else:
            remap[hit] = dst
    if unknown:
        raise SelectionError(f'{", ".join(unknown)}: no such topic in {path} (its topics: '
                             f'{", ".join(recorded) or "none"})')
    return wanted, remap
