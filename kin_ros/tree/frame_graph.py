"""The transform tree as observed on the wire: per-edge statistics, YAML, DOT and a PNG.

``FrameGraphRecorder`` counts the ``TransformStamped`` messages of each child frame (parent,
broadcaster, rate, oldest and most recent stamp). ``frames_yaml`` writes tf2's
``allFramesAsYAML`` layout; ``frames_dot`` Graphviz DOT text as tf2's ``view_frames`` does;
``render_tree_png`` draws the same tree with matplotlib, so no Graphviz is needed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
import threading

from geometry_msgs.msg import TransformStamped
import yaml

from kin_ros.ros.conversions import time_msg_to_ns
from kin_ros.tree.introspection import dot_text

__all__ = ['EdgeStats', 'FrameGraphRecorder', 'frames_yaml', 'frames_dot', 'render_tree_png']


@dataclass
class EdgeStats:
    """What was received for one child frame (stamps in integer ns)."""

    parent: str
    child: str
    broadcaster: str
    static: bool
    count: int = 0
    oldest_ns: int = 0
    newest_ns: int = 0
    first_receive_ns: int = 0
    last_receive_ns: int = 0
    delays_s: list[float] = field(default_factory=list)

    @property
    def rate_hz(self) -> float:
        """Messages per second over the stamps seen (tf2 reports 10000 for static)."""
        if self.static:
            return 10000.0
        span = (self.newest_ns - self.oldest_ns) * 1e-9
        return (self.count - 1) / span if self.count > 1 and span > 0 else 0.0

    @property
    def buffer_length_s(self) -> float:
        """Seconds between the oldest and most recent stamp."""
        return 0.0 if self.static else (self.newest_ns - self.oldest_ns) * 1e-9


class FrameGraphRecorder:
    """Collect ``EdgeStats`` from transform messages (thread-safe)."""

    def __init__(self, keep_delays: int = 1000):
        """Keep at most ``keep_delays`` receive delays per edge (for ``tf_monitor``)."""
        self.keep_delays = keep_delays
        self._edges: dict[str, EdgeStats] = {}
        self._lock = threading.Lock()

    def add(self, msg: TransformStamped, authority: str, static: bool, now_ns: int) -> None:
        """Record one message received at ``now_ns`` (the node clock, ns)."""
        stamp_ns = time_msg_to_ns(msg.header.stamp)
        child = msg.child_frame_id
        with self._lock:
            edge = self._edges.get(child)
            if edge is None or edge.parent != msg.header.frame_id or edge.static != static:
                edge = EdgeStats(msg.header.frame_id, child, authority, static,
                                 oldest_ns=stamp_ns, newest_ns=stamp_ns,
                                 first_receive_ns=now_ns)
                self._edges[child] = edge
            edge.count += 1
            edge.broadcaster = authority
            edge.oldest_ns = min(edge.oldest_ns, stamp_ns)
            edge.newest_ns = max(edge.newest_ns, stamp_ns)
            edge.last_receive_ns = now_ns
            if not static:
                edge.delays_s.append((now_ns - stamp_ns) * 1e-9)
                if len(edge.delays_s) > self.keep_delays:
                    del edge.delays_s[:len(edge.delays_s) - self.keep_delays]

    def edges(self) -> list[EdgeStats]:
        """Return a snapshot of every edge, sorted by child frame."""
        with self._lock:
            return [EdgeStats(**{**e.__dict__, 'delays_s': list(e.delays_s)})
                    for _, e in sorted(self._edges.items())]

    def reset(self) -> None:
        """Forget everything recorded."""
        with self._lock:
            self._edges.clear()


def frames_yaml(edges: list[EdgeStats]) -> str:
    """Return tf2's frames YAML, one mapping per child frame (times in seconds).

    Keys: ``parent, broadcaster, rate, most_recent_transform, oldest_transform,
    buffer_length`` as tf2 writes them, plus ``static``.
    """
    doc = {}
    for e in edges:
        doc[e.child] = {
            'parent': e.parent,
            'broadcaster': e.broadcaster,
            'rate': round(e.rate_hz, 3),
            'most_recent_transform': round(e.newest_ns * 1e-9, 6),
            'oldest_transform': round(e.oldest_ns * 1e-9, 6),
            'buffer_length': round(e.buffer_length_s, 3),
            'static': e.static,
        }
    return yaml.safe_dump(doc, sort_keys=True, default_flow_style=False)


def _edge_label(e: EdgeStats) -> str:
    return (f'Broadcaster: {dot_text(e.broadcaster)}\\nAverage rate: {e.rate_hz:.3f}\\n'
            f'Most recent transform: {e.newest_ns * 1e-9:.3f}\\n'
            f'Oldest transform: {e.oldest_ns * 1e-9:.3f}\\n'
            f'Buffer length: {e.buffer_length_s:.3f}' + ('\\nstatic' if e.static else ''))


def frames_dot(edges: list[EdgeStats], now_ns: int | None = None) -> str:
    """Return the tree as Graphviz DOT, each edge labelled as tf2's ``view_frames`` does."""
    lines = ['digraph G {']
    for e in edges:
        lines.append(f'"{dot_text(e.parent)}" -> "{dot_text(e.child)}"'
                     f'[label=" {_edge_label(e)}\\n"];')
    if now_ns is not None:
        lines.append('edge [style=invis];')
        lines.append(' subgraph cluster_legend { style=bold; color=black; label ="view_frames '
                     'Result";')
        lines.append(f'"Recorded at time: {now_ns * 1e-9:.3f}"[ shape=plaintext ] ;')
        lines.append('}')
    lines.append('}')
    return '\n'.join(lines) + '\n'


def _layout(edges: list[EdgeStats]) -> dict[str, tuple[float, float]]:
    """Place roots at the top and children below, leaves spread evenly (x, depth).

    Iterative (a deep chain of frames is as easy as a wide tree); a frame met again through
    a loop is placed once.
    """
    children: dict[str, list[str]] = {}
    parents = {}
    for e in edges:
        children.setdefault(e.parent, []).append(e.child)
        parents[e.child] = e.parent
    nodes = sorted(set(children) | set(parents))
    roots = [n for n in nodes if n not in parents] or nodes[:1]
    pos: dict[str, tuple[float, float]] = {}
    next_x = 0.0
    seen: set[str] = set()
    for start in sorted(roots) + nodes:   # then frames only reachable through a loop
        if start in seen:
            continue
        seen.add(start)
        # (node, depth, kids to place, x of the kids placed)
        stack = [(start, 0, sorted(k for k in children.get(start, [])), [])]
        while stack:
            node, depth, kids, xs = stack[-1]
            while kids and kids[0] in seen:
                xs.append(pos.get(kids.pop(0), (next_x, 0.0))[0])
            if kids:
                kid = kids.pop(0)
                seen.add(kid)
                stack.append((kid, depth + 1, sorted(children.get(kid, [])), []))
                continue
            stack.pop()
            if xs:
                x = (min(xs) + max(xs)) / 2
            else:
                x = next_x
                next_x += 1.0
            pos[node] = (x, float(depth))
            if stack:
                stack[-1][3].append(x)
    return pos


#: The largest figure side (inches): at 110 dpi well under Agg's 2**16 pixels.
_MAX_FIGURE_IN = 250.0
#: Past this many edges the edge labels (broadcaster, rate) are left out: unreadable anyway.
_MAX_LABELLED_EDGES = 200


def render_tree_png(edges: list[EdgeStats], path: str | Path, title: str = '') -> Path:
    """Draw the frame tree with matplotlib (boxes, arrows parent -> child, edge labels).

    A tree of more than 200 edges is drawn without edge labels, on at most 250 x 250 inches.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    pos = _layout(edges)
    width = max(1.0, max((x for x, _ in pos.values()), default=0.0) + 1.0)
    depth = max(1.0, max((y for _, y in pos.values()), default=0.0) + 1.0)
    fig = Figure(figsize=(min(_MAX_FIGURE_IN, max(6.0, 2.6 * width)),
                          min(_MAX_FIGURE_IN, max(3.0, 2.2 * depth))))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.set_axis_off()
    labelled = len(edges) <= _MAX_LABELLED_EDGES
    for e in edges:
        (x0, y0), (x1, y1) = pos[e.parent], pos[e.child]
        ax.annotate('', xy=(x1, -y1 + 0.12), xytext=(x0, -y0 - 0.12),
                    arrowprops={'arrowstyle': '->', 'color': 'grey', 'lw': 1.2})
        if not labelled:
            continue
        if e.static:
            label = f'{e.broadcaster}\nstatic'
        else:
            label = (f'{e.broadcaster}\n{e.rate_hz:.1f} Hz, {e.buffer_length_s:.2f} s\n'
                     f'newest {e.newest_ns * 1e-9:.3f}\noldest {e.oldest_ns * 1e-9:.3f}')
        # On the edge, nearer the child: siblings' labels then sit apart.
        f = 0.6
        ax.text(x0 + f * (x1 - x0), -(y0 + f * (y1 - y0)), label, fontsize=6.5, va='center',
                ha='center', color='dimgrey',
                bbox={'boxstyle': 'round,pad=0.2', 'facecolor': 'white', 'edgecolor': 'none',
                      'alpha': 0.85})
    for name, (x, y) in pos.items():
        ax.text(x, -y, name, ha='center', va='center', fontsize=10,
                bbox={'boxstyle': 'round,pad=0.4', 'facecolor': '#e8f0ff',
                      'edgecolor': '#3060a0'})
    ax.set_xlim(-0.7, width - 0.3)
    ax.set_ylim(-depth + 0.4, 0.6)
    ax.set_title(title or 'view_frames', fontsize=11)
    out = Path(path)
    fig.savefig(out, dpi=110, bbox_inches='tight')
    return out
