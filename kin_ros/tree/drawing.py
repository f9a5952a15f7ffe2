"""Pictures of a transform tree, with matplotlib (imported only inside the functions).

- ``render_tree_png(edges, path)``: the tree as boxes and arrows parent -> child, each edge
  labelled with its broadcaster and rate (``kin_ros.tree.frame_graph.EdgeStats``), so no
  Graphviz is needed;
- ``plot_frames({'map': T_map_map, 'base_link': T_map_base, ...}, reference='map')``: every
  frame's axes in 3D (x red, y green, z blue, labelled) at its pose in the reference frame;
  ``plot_buffer_frames(buffer, 'map')`` does the same for every frame a ``Buffer`` (or core
  ``TransformBuffer``) can place in ``map``. No display needed: pass ``ax`` or save the
  returned figure.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping

import numpy as np

from kin_ros.geometry import Transform

if TYPE_CHECKING:
    from kin_ros.tree.frame_graph import EdgeStats

__all__ = ['AXIS_COLOURS', 'draw_frame_axes', 'plot_frames', 'plot_buffer_frames',
           'frame_poses_in', 'render_tree_png']

#: Colours of the x, y and z axes (RGB = xyz, as rviz draws them).
AXIS_COLOURS = ('red', 'green', 'blue')


def draw_frame_axes(ax: Any, T_ref_frame: Transform, label: str | None = None,
                    length: float = 0.3, linewidth: float = 2.0) -> None:
    """Draw one frame's x (red), y (green), z (blue) axes of ``length`` metres on a 3D ``ax``.

    ``T_ref_frame`` places the frame in the axes' reference frame; ``label`` is written at
    its origin.
    """
    origin = np.asarray(T_ref_frame.translation, dtype=float)
    R = T_ref_frame.rotation.to_matrix()
    for i, (colour, name) in enumerate(zip(AXIS_COLOURS, 'xyz')):
        tip = origin + length * R[:, i]
        ax.plot([origin[0], tip[0]], [origin[1], tip[1]], [origin[2], tip[2]],
                color=colour, linewidth=linewidth)
        ax.text(tip[0], tip[1], tip[2], name, color=colour, fontsize=7)
    if label:
        ax.text(origin[0], origin[1], origin[2], f' {label}', color='black', fontsize=9)


def _set_equal_limits(ax: Any, points: np.ndarray, margin: float) -> None:
    lo, hi = points.min(axis=0) - margin, points.max(axis=0) + margin
    centre, half = (lo + hi) / 2, float(np.max(hi - lo)) / 2
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    try:
        ax.set_box_aspect((1, 1, 1))
    except AttributeError:  # pragma: no cover - very old matplotlib
        pass


def plot_frames(poses: Mapping[str, Transform], reference: str = '', *, ax: Any = None,
                length: float | None = None, title: str | None = None) -> Any:
    """Draw each ``poses[name]`` (``T_reference_name``) as labelled axes; return the figure.

    ``length`` defaults to a quarter of the largest distance between origins (min 0.1 m).
    Without ``ax`` a new figure is made (``matplotlib.figure.Figure``, no pyplot state).
    """
    if ax is None:
        from matplotlib.figure import Figure
        fig = Figure(figsize=(7, 6))
        ax = fig.add_subplot(projection='3d')
    else:
        fig = ax.figure
    origins = np.array([np.asarray(T.translation, dtype=float) for T in poses.values()]
                       or [np.zeros(3)])
    extent = float(np.max(np.ptp(origins, axis=0))) if len(origins) > 1 else 0.0
    if length is None:
        length = max(0.1, extent / 4)
    for name, T in poses.items():
        draw_frame_axes(ax, T, name, length)
    tips = np.vstack([origins, origins + length, origins - length])
    _set_equal_limits(ax, tips, 0.05 * max(length, extent))
    ax.set_xlabel('x (m)')
    ax.set_ylabel('y (m)')
    ax.set_zlabel('z (m)')
    ax.set_title(title if title is not None else f'frames in {reference}' if reference else '')
    return fig


def frame_poses_in(buffer: Any, reference: str, time_ns: int = 0) -> dict[str, Transform]:
    """Return ``T_reference_frame`` for every frame the buffer can place in ``reference``.

    ``buffer`` is a ``kin_ros.ros.Buffer`` or a core ``TransformBuffer``; frames that cannot be
    looked up (not connected, no common time) are left out.
    """
    core = getattr(buffer, 'core', buffer)
    poses: dict[str, Transform] = {}
    for frame in sorted(core.frames()):
        try:
            poses[frame] = core.lookup_transform(reference, frame, time_ns).transform
        except Exception:  # noqa: BLE001 - tf2's exceptions: the frame is not placeable
            continue
    return poses


def plot_buffer_frames(buffer: Any, reference: str, time_ns: int = 0, **kwargs: Any) -> Any:
    """Draw every frame of ``buffer`` at its pose in ``reference``; return the figure."""
    return plot_frames(frame_poses_in(buffer, reference, time_ns), reference, **kwargs)


# -- the tree as a graph ------------------------------------------------------------------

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
