"""Draw coordinate frames as axes in 3D (x red, y green, z blue, labelled), for notebooks.

``plot_frames({'map': T_map_map, 'base_link': T_map_base, ...}, reference='map')`` draws every
frame's axes at its pose in the reference frame.
``plot_buffer_frames(buffer, 'map')`` does the same for every frame a ``Buffer`` (or core
``TransformBuffer``) can place in ``map``. Needs only matplotlib (no display: pass ``ax`` or
save the returned figure).
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from kin_ros.geometry import Transform

__all__ = ['AXIS_COLOURS', 'draw_frame_axes', 'plot_frames', 'plot_buffer_frames',
           'frame_poses_in']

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
