"""``make demo``: two robots in one world, recorded, questioned live, summarised.

1. ``bringup config/demo.yaml`` (a child process): robot1 (differential drive, R = 0.05 m,
   L = 0.15 m) and car1 (Ackermann) with their drivers, and the static frames
   ``world -> robot1/odom``, ``world -> car1/odom``, ``robot1/base_link -> robot1/camera``.
2. ``mcap_record`` (a child process) records the topics of ``demo.record`` to ``runs/demo``.
3. Once a second this process answers "where is the object seen by robot1's camera, in
   car1's frame?" through a ``Buffer`` fed by a ``TransformListener``.
4. At the end (or on Ctrl-C) it stops the recorder first, then the scene, and prints the
   summary, the frame tree, and where the files are; it writes ``trajectories.png`` and
   ``frames.png`` into the recording directory.

``demo --live`` also starts ``foxglove_bridge`` on ``ws://127.0.0.1:8765``.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import shutil
import signal
import sys
import time
from typing import Sequence

from kin_ros.arguments import ArgumentParser
from kin_ros.dds_env import local_ros_environment
from kin_ros.demo.children import Child, start_child, stop_children
from kin_ros.demo.settings import DemoSettings, load_settings

__all__ = ['parse_command_line', 'prepare_output', 'main']

#: Seconds between two answers to the question.
ANSWER_PERIOD = 1.0
#: Seconds to wait for the scene's transform tree and the recorder's subscriptions.
STARTUP_TIMEOUT = 30.0
LIVE_PORT = 8765
#: Seconds between the recorder's subscriptions appearing and the first answer.
SETTLE_TIME = 0.5


def _positive(text: str) -> float:
    value = float(text)
    if not value > 0.0:
        raise argparse.ArgumentTypeError(f'must be > 0, not {text}')
    return value


def parse_command_line(argv: Sequence[str]) -> argparse.Namespace:
    """Parse the demo's options (``--duration``, ``--output``, ``--config``, ``--live``)."""
    parser = ArgumentParser(
        prog='demo', description='Two robots in one world frame: bring up, record, ask where '
        "robot1's camera sees an object in car1's frame, summarise.")
    parser.add_argument('--duration', type=_positive, default=None, metavar='SECONDS',
                        help='seconds to drive and record (default: demo.duration, 20)')
    parser.add_argument('--output', type=Path, default=None, metavar='DIR',
                        help='recording directory (default: demo.output, runs/demo); a '
                             'previous recording there is replaced')
    parser.add_argument('--config', default=None, metavar='YAML',
                        help='scene file (default: config/demo.yaml)')
    parser.add_argument('--live', action='store_true',
                        help=f'also start foxglove_bridge on ws://127.0.0.1:{LIVE_PORT}')
    parser.add_argument('--live-port', type=int, default=LIVE_PORT, metavar='PORT',
                        help=f'port of the live view (default {LIVE_PORT})')
    return parser.parse_args(list(argv))


def say(text: str = '') -> None:
    """Print one line of progress at once."""
    print(text, flush=True)


def prepare_output(output: Path) -> None:
    """Make ``output`` an empty directory, replacing a previous recording there.

    Refuses (ValueError) to delete a directory holding anything but a recording and the
    demo's pictures.
    """
    if output.exists():
        if not output.is_dir():
            raise ValueError(f'{output} exists and is not a directory')
        ours = {'.mcap', '.yaml', '.png'}
        foreign = [p.name for p in output.iterdir() if p.is_dir() or p.suffix not in ours]
        if foreign:
            raise ValueError(f'{output} holds other files ({", ".join(sorted(foreign)[:3])}); '
                             'choose another --output or remove it')
        shutil.rmtree(output)
    output.parent.mkdir(parents=True, exist_ok=True)


def use_local_dds() -> None:
    """Keep this process and its children's DDS on this machine unless the user chose a range.

    ``kin_ros.dds_env.local_ros_environment`` (Fast DDS unless set, the venv's prefix on
    ``AMENT_PREFIX_PATH``, ``LOCALHOST``); an explicit ``ROS_AUTOMATIC_DISCOVERY_RANGE`` and
    the ``ROS_DOMAIN_ID`` are kept as they are.
    """
    chosen = os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE')
    local_ros_environment()
    if chosen:
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = chosen


def _raise_interrupt(signum, frame) -> None:
    raise KeyboardInterrupt


def _fmt_point(p: Sequence[float]) -> str:
    return '(' + ', '.join(f'{v:+.4f}' for v in p) + ')'


def _start(settings: DemoSettings, live_port: int | None, logs: Path,
           children: list[Child]) -> None:
    """Start the recorder, the scene and (with a ``live_port``) the bridge, into children."""
    children.append(start_child('mcap_record', 'kin_ros.nodes.mcap_record',
                                ['-o', settings.output, *settings.record], logs))
    say(f'demo: [1/4] recording to {settings.output}/ (mcap_record, pid {children[-1].pid}: '
        f'{", ".join(settings.record)})')
    children.append(start_child('bringup', 'kin_ros.nodes.bringup', [settings.config], logs))
    say(f'demo: [2/4] bringing up {settings.config} (bringup, pid {children[-1].pid}): '
        'robot1 diff drive (R = 0.05 m, L = 0.15 m) driving a figure eight, car1 Ackermann '
        'doing lane changes, static frames world -> robot1/odom, world -> car1/odom, '
        'robot1/base_link -> robot1/camera')
    if live_port is not None:
        args = ['--ros-args', '-p', f'port:={live_port}']
        params = settings.config.parent / 'foxglove_bridge.yaml'
        if params.exists():
            args[1:1] = ['--params-file', str(params)]
        children.append(start_child('foxglove_bridge', 'kin_ros.nodes.foxglove_bridge', args,
                                    logs))
        say(f'demo: starting the live view (foxglove_bridge, pid {children[-1].pid})')


def _announce_live(bridge: Child, settings: DemoSettings, port: int,
                   timeout: float = 20.0) -> None:
    """Wait for the bridge to listen, then say how to open it (or why it could not start)."""
    url = f'ws://127.0.0.1:{port}'
    deadline = time.monotonic() + timeout
    def listening() -> bool:
        return bridge.running() and f'on {url}' in bridge.tail(50)

    while time.monotonic() < deadline and bridge.running() and not listening():
        time.sleep(0.1)
    if listening():
        layout = settings.config.parent / 'foxglove_layout.json'
        say(f'demo: live view on {url}: in Foxglove, "Open connection" -> "Foxglove '
            f'WebSocket" -> {url}; then Layouts -> "Import from file..." -> {layout} '
            "(3D panel in world, both robots' speeds)")
    else:
        say(f'demo: the live view did not start (another port: demo --live --live-port N); '
            f'the demo goes on without it. foxglove_bridge says:\n{bridge.tail(5)}')


def _check_alive(children: Sequence[Child]) -> None:
    for child in children:
        if not child.running():
            raise RuntimeError(f'{child.name} exited early (code {child.proc.returncode}); its '
                               f'log {child.log} ends with:\n{child.tail()}')


def _wait_ready(question, settings: DemoSettings, children: Sequence[Child]) -> None:
    """Wait until the question's path is known and the recorder subscribes the odometry."""
    def alive() -> bool:
        return all(c.running() for c in children)

    def recording() -> bool:
        topics = ['/tf', *(settings.odom_topic(r) for r in settings.robots)]
        return all(question.subscribed_by(t, 'mcap_record') for t in topics)

    ok = question.wait_until(lambda: question.can_answer() and recording(), STARTUP_TIMEOUT,
                             alive)
    _check_alive(children)
    if not ok:
        raise RuntimeError(f'no transform {settings.target} <- {settings.source} after '
                           f'{STARTUP_TIMEOUT:.0f} s; bringup log:\n{children[1].tail()}')
    # The graph shows the recorder's subscriptions a moment before the publishers match them.
    time.sleep(SETTLE_TIME)


def _ask_loop(question, settings: DemoSettings, children: Sequence[Child]) -> int:
    """Answer once a second for ``settings.duration`` seconds; return the number of answers."""
    from kin_ros.ros import TransformException

    say(f'demo: [3/4] driving for {settings.duration:g} s. Where is the object at '
        f'{_fmt_point(settings.point)} m in {settings.source}, in {settings.target}? '
        f'p_target = T_target_source p_source at the latest common time:')
    start = time.monotonic()
    answers = 0
    next_at = start
    while True:
        now = time.monotonic()
        if now - start >= settings.duration:
            return answers
        if now >= next_at:
            _check_alive(children)
            try:
                a = question.ask()
                answers += 1
                say(f'  {now - start:5.1f} s  object in {a.frame}: {_fmt_point(a.point)} m  '
                    f'(stamp {a.stamp_ns} ns)')
            except TransformException as err:
                say(f'  {now - start:5.1f} s  no answer yet: {type(err).__name__}: {err}')
            next_at += ANSWER_PERIOD
        time.sleep(max(0.0, min(next_at, start + settings.duration) - time.monotonic()))


def _report(settings: DemoSettings, edges: list) -> None:
    """Print the summary from the recording and write the pictures."""
    from kin_ros.bag import summary
    from kin_ros.demo.report import parents_of, robot_summaries, tree_text, write_pictures

    out = settings.output
    info = summary(out)
    say(f'demo: recorded {info.message_count} messages on {len(info.topics)} topics, '
        f'{info.duration_ns * 1e-9:.1f} s, {info.size_bytes / 1024:.0f} KiB'
        + ('' if info.complete else ' (incomplete: run `kin_ros bag recover`)'))
    for robot in robot_summaries(out, settings.robots, settings.world):
        say(f'  {robot.name}: {robot.messages} odometry messages ({robot.rate_hz:.0f} Hz), '
            f'travelled {robot.distance_m:.2f} m, final pose in {robot.frame}: '
            f'x = {robot.x:+.3f} m, y = {robot.y:+.3f} m, yaw = {robot.yaw:+.3f} rad')
    say('demo: the frame tree:')
    for line in tree_text(parents_of(out)).splitlines():
        say('  ' + line)
    trajectories, frames = out / 'trajectories.png', out / 'frames.png'
    try:
        written = write_pictures(out, edges, trajectories, frames)
    except Exception as err:  # noqa: BLE001 - the recording is what matters
        say(f'demo: could not draw the pictures: {type(err).__name__}: {err}')
        written = []
    say(f'demo: files in {out}/: ' + ', '.join(
        sorted(p.name for p in out.iterdir())))
    if written:
        say('demo: pictures: ' + ', '.join(str(p) for p in written))
    say(f'demo: replay it:  mcap_replay {out}   (ros2 run kin_ros mcap_replay {out})')
    say(f'demo: inspect it: kin_ros bag info {out};  plot it: kin_ros bag plot {out}')


def main(args: Sequence[str] | None = None) -> int:
    """Run the demo; return 0 on success (also after Ctrl-C), 1 if a part failed."""
    opts = parse_command_line(sys.argv[1:] if args is None else args)
    try:
        settings = load_settings(opts.config).with_overrides(duration=opts.duration,
                                                             output=opts.output)
        prepare_output(settings.output)
    except ValueError as err:
        print(f'demo: {err}', file=sys.stderr)
        return 2
    use_local_dds()
    signal.signal(signal.SIGTERM, _raise_interrupt)
    logs = settings.output.with_name(settings.output.name + '_logs')
    began = time.monotonic()
    children: list[Child] = []
    question = None
    edges: list = []
    codes: dict[str, int] = {}
    status = 0
    try:
        _start(settings, opts.live_port if opts.live else None, logs, children)
        from kin_ros.demo.question import LiveQuestion
        question = LiveQuestion(settings.source, settings.point, settings.target)
        if opts.live:
            _announce_live(children[2], settings, opts.live_port)
        say('demo: waiting for the transform tree and the recorder ...')
        _wait_ready(question, settings, children[:2])
        _ask_loop(question, settings, children[:2])
    except KeyboardInterrupt:
        say('\ndemo: interrupted: stopping the recorder first, so the recording stays valid')
    except RuntimeError as err:
        say(f'demo: {err}')
        status = 1
    finally:
        # No second Ctrl-C may cut the shutdown short: every stop below is bounded.
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            say('demo: [4/4] stopping mcap_record, then bringup' +
                (', foxglove_bridge' if opts.live else ''))
            codes = stop_children(children)
            if question is not None:
                edges = question.edges()
                question.close()
        finally:
            signal.signal(signal.SIGINT, previous)
    if codes.get('mcap_record', 0) not in (0, -signal.SIGINT):
        say(f'demo: mcap_record exited with {codes["mcap_record"]}; its log: {logs}')
    try:
        _report(settings, edges)
    except KeyboardInterrupt:
        say(f'\ndemo: summary skipped; the recording in {settings.output}/ is complete')
    except Exception as err:  # noqa: BLE001 - say what is missing, keep the exit code honest
        say(f'demo: no summary: {type(err).__name__}: {err}')
        status = 1
    say(f'demo: done in {time.monotonic() - began:.1f} s (logs of the children: {logs}/)')
    return status


if __name__ == '__main__':
    sys.exit(main())
