"""Views of a transform tree for people and tools: per-frame facts, YAML (tf2's), Graphviz.

The queries at the end (:func:`parent_of`, :func:`frame_infos`, ...) read a
:class:`~kin_ros.tree.store.Store` under its lock for :class:`~kin_ros.tree.TransformBuffer`.
"""

from dataclasses import dataclass
import json
import re

from kin_ros.tree.cache import Cache, format_stamp
from kin_ros.tree.store import Store, frame_arg, time_arg
from kin_ros.units import rate_hz

NO_AUTHORITY = 'no recorded authority'


@dataclass(frozen=True)
class FrameInfo:
    """What the buffer holds about one child frame's transform to its parent.

    Stamps in integer nanoseconds; ``rate_hz`` is tf2's estimate (``kin_ros.units.rate_hz``:
    samples over the span they cover, spans under 100 us counted as 100 us); 0.0 for a
    static frame.
    """

    frame: str
    parent: str
    authority: str
    static: bool
    samples: int
    latest_stamp_ns: int
    oldest_stamp_ns: int
    rate_hz: float

    @property
    def buffer_length_s(self) -> float:
        """Time span of the samples held, seconds."""
        return (self.latest_stamp_ns - self.oldest_stamp_ns) * 1e-9

    @classmethod
    def of(cls, frame: str, cache: Cache) -> 'FrameInfo':
        """Summarise a :mod:`kin_ros.tree.cache` cache (the caller holds the buffer's lock)."""
        latest, oldest, n = cache.latest_stamp(), cache.oldest_stamp(), len(cache)
        rate = 0.0 if cache.static else rate_hz(n, latest - oldest)
        return cls(frame=frame, parent=cache.latest_parent(), authority=cache.authority,
                   static=cache.static, samples=n, latest_stamp_ns=latest,
                   oldest_stamp_ns=oldest, rate_hz=rate)


_PLAIN_KEY = re.compile(r'[A-Za-z_/][A-Za-z0-9_/.\-]*\Z')


def _quote(s: str) -> str:
    """Return a YAML scalar: tf2's single quotes, JSON's double quotes around a control."""
    if any(ord(c) < 0x20 or 0x7f <= ord(c) < 0xa0 or c in '\u2028\u2029\ufeff' for c in s):
        return json.dumps(s)
    return "'" + s.replace("'", "''") + "'"


def yaml_key(s: str) -> str:
    """Return a frame id as a YAML mapping key: as tf2 writes it when plain, else quoted."""
    return s if _PLAIN_KEY.match(s) and s not in ('true', 'false', 'null', 'yes', 'no',
                                                   'on', 'off', '~') else _quote(s)


def frames_as_yaml(infos: dict[str, FrameInfo], current_time_ns: int = 0, *,
                   mark_static: bool = False) -> str:
    """Format frame facts exactly as tf2's ``allFramesAsYAML`` does (``[]`` when empty).

    The one frames YAML writer (the buffer's text, ``view_frames``' file). As tf2, a static
    frame shows ``rate: 10000.000`` (one sample over tf2's 100 us floor) and stamps
    ``0.000000``; ``transform_delay`` (seconds) only with ``current_time_ns``. Frame ids
    that are not plain names (``:``, quotes, newlines ...) are quoted, so none can forge an
    entry. ``mark_static`` adds ``static: true|false`` last in each entry (a key tf2's
    readers, which take keys by name, ignore).
    """
    if not infos:
        return '[]'
    lines = []
    for f, i in infos.items():
        latest, oldest = (0, 0) if i.static else (i.latest_stamp_ns, i.oldest_stamp_ns)
        rate = rate_hz(1, 0) if i.static else i.rate_hz
        lines.append(f'{yaml_key(f)}: ')
        lines.append(f'  parent: {_quote(i.parent)}')
        lines.append(f'  broadcaster: {_quote(i.authority or NO_AUTHORITY)}')
        lines.append(f'  rate: {rate:.3f}')
        lines.append(f'  most_recent_transform: {format_stamp(latest)}')
        lines.append(f'  oldest_transform: {format_stamp(oldest)}')
        if current_time_ns:
            lines.append(f'  transform_delay: {(current_time_ns - latest) * 1e-9:.3f}')
        lines.append(f'  buffer_length: {(latest - oldest) * 1e-9:.3f}')
        if mark_static:
            lines.append(f'  static: {"true" if i.static else "false"}')
    return '\n'.join(lines) + '\n'


def dot_text(s: str) -> str:
    """Return ``s`` for a Graphviz double-quoted string: backslashes, quotes, breaks escaped."""
    return (s.replace('\\', '\\\\').replace('"', '\\"').replace('\r', '\\r')
            .replace('\n', '\\n'))


def _dot_id(s: str) -> str:
    return f'"{dot_text(s)}"'


def frames_as_dot(infos: dict[str, FrameInfo], current_time_ns: int = 0) -> str:
    """Return a Graphviz ``digraph``: an edge parent -> child per frame, labelled like tf2's.

    The one frames DOT writer (the buffer's ``to_dot``, ``view_frames``' file); a static
    frame's label says ``Static`` where a dynamic one gives its rate.
    """
    out = ['digraph G {']
    if not infos:
        out.append('"no tf data received"')
    for f, i in infos.items():
        label = [f'Broadcaster: {i.authority or NO_AUTHORITY}']
        if i.static:
            label.append('Static')
        else:
            label.append(f'Average rate: {i.rate_hz:.3f} Hz')
        label.append(f'Most recent transform: {format_stamp(i.latest_stamp_ns)}')
        if current_time_ns:
            label.append(f'({(current_time_ns - i.latest_stamp_ns) * 1e-9:.3f} sec old)')
        label.append(f'Buffer length: {i.buffer_length_s:.3f} sec')
        text = '\\n'.join(dot_text(s) for s in label) + '\\n'
        out.append(f'{_dot_id(i.parent)} -> {_dot_id(f)}[label="{text}"];')
    roots = sorted({i.parent for i in infos.values()} - set(infos))
    if roots:
        stamp = f'Recorded at time: {format_stamp(current_time_ns)}' if current_time_ns else ''
        out.append('edge [style=invis];')
        out.append('subgraph cluster_legend { style=bold; color=black; '
                   'label="view_frames Result"; '
                   f'"legend"[shape=plaintext, label="{stamp}"]; }}')
        out.extend(f'"legend" -> {_dot_id(r)};' for r in roots)
    out.append('}')
    return '\n'.join(out) + '\n'


def frame_infos(store: Store) -> dict[str, FrameInfo]:
    """Return :class:`FrameInfo` for every frame of ``store`` that has a parent, by frame id."""
    with store.lock:
        return {f: FrameInfo.of(f, c) for f, c in sorted(store.caches.items())}


def frame_info(store: Store, frame: str) -> FrameInfo | None:
    """Return the facts about ``frame``'s transform to its parent, None if it has none."""
    frame = frame_arg(frame, 'frame_info', 'frame')
    with store.lock:
        c = store.caches.get(frame)
        return None if c is None else FrameInfo.of(frame, c)


def parent_of(store: Store, frame: str, time_ns: int = 0) -> str | None:
    """Return the parent of ``frame`` at ``time_ns`` (0: newest), None for a root.

    Raises LookupException for an unknown frame, ExtrapolationException if the time is
    outside the frame's data.
    """
    frame = frame_arg(frame, 'parent_of', 'frame')
    time_ns = time_arg(time_ns, 'parent_of')
    with store.lock:
        c = store.caches.get(frame)
        if c is None:
            if frame in store.parent_refs:
                return None
            raise store.unknown(frame, 'parent_of argument frame')
        if time_ns == 0:
            return c.latest_parent()
        e = c.at(time_ns)
        if e is None:
            cls, why = c.miss(time_ns)
            raise cls(why + f' for frame [{frame}]')
        return e[0]
