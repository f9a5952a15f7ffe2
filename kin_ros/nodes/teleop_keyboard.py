"""Drive from the terminal, as teleop_twist_keyboard does: ``ros2 run kin_ros teleop_keyboard``.

The key layout and speed keys are teleop_twist_keyboard's; the last motion key holds until
another key or space/k stops it, and the command is re-sent at ``repeat_rate`` Hz so that a
simulator's ``cmd_vel_timeout`` does not brake between key presses.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import os
import select
import sys
import threading
from typing import Any, Sequence

from geometry_msgs.msg import Twist, TwistStamped
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.qos import QoSProfile

from kin_ros.nodes.runtime import Ending, Spin, run
from kin_ros.ros.conversions import twist_msg

__all__ = ['HELP', 'MOVE_KEYS', 'SPEED_KEYS', 'TeleopState', 'apply_key', 'twist_of',
           'TeleopKeyboard', 'main']

HELP = """
Reading from the keyboard and publishing to cmd_vel
---------------------------
Moving around:
   u    i    o
   j    k    l
   m    ,    .

q/z : increase/decrease max speeds by 10%
w/x : increase/decrease only linear speed by 10%
e/c : increase/decrease only angular speed by 10%
space or k : stop

CTRL-C to quit
"""

#: key -> (linear direction, angular direction), as teleop_twist_keyboard's moveBindings.
MOVE_KEYS: dict[str, tuple[int, int]] = {
    'i': (1, 0), 'o': (1, -1), 'j': (0, 1), 'l': (0, -1), 'u': (1, 1),
    ',': (-1, 0), '.': (-1, 1), 'm': (-1, -1),
}
#: key -> (linear factor, angular factor), as teleop_twist_keyboard's speedBindings.
SPEED_KEYS: dict[str, tuple[float, float]] = {
    'q': (1.1, 1.1), 'z': (0.9, 0.9), 'w': (1.1, 1.0), 'x': (0.9, 1.0), 'e': (1.0, 1.1),
    'c': (1.0, 0.9),
}
STOP_KEYS = (' ', 'k')
QUIT_KEYS = ('\x03', '\x04')  # Ctrl-C, Ctrl-D


@dataclass(frozen=True)
class TeleopState:
    """Current speeds (m/s, rad/s) and the held motion direction (-1, 0, 1 each)."""

    speed: float = 0.5
    turn: float = 1.0
    linear: int = 0
    angular: int = 0


def apply_key(state: TeleopState, key: str) -> tuple[TeleopState, bool]:
    """Return the state after ``key`` and whether the user asked to quit.

    Motion keys set the direction; speed keys scale the speeds (and keep the direction);
    space and k stop; unknown keys are ignored; Ctrl-C / Ctrl-D quit.
    """
    if key in QUIT_KEYS:
        return replace(state, linear=0, angular=0), True
    if key in MOVE_KEYS:
        lin, ang = MOVE_KEYS[key]
        return replace(state, linear=lin, angular=ang), False
    if key in SPEED_KEYS:
        fs, ft = SPEED_KEYS[key]
        return replace(state, speed=state.speed * fs, turn=state.turn * ft), False
    if key in STOP_KEYS:
        return replace(state, linear=0, angular=0), False
    return state, False


def twist_of(state: TeleopState) -> tuple[float, float]:
    """Return (linear.x, angular.z) for a state: direction times speed."""
    return state.linear * state.speed, state.angular * state.turn


class TeleopKeyboard(Node):
    """Publish ``cmd_vel`` from keys fed to ``on_key`` (the terminal thread in ``main``)."""

    def __init__(self, node_name: str | None = None, **node_kwargs: Any) -> None:
        """Declare the parameters and create the publisher and the repeat timer."""
        super().__init__(node_name or 'teleop_keyboard', **node_kwargs)
        ro = ParameterDescriptor(read_only=True)
        speed = self.declare_parameter('speed', 0.5, ro).value
        turn = self.declare_parameter('turn', 1.0, ro).value
        self.stamped = self.declare_parameter('stamped', False, ro).value
        self.frame_id = self.declare_parameter('frame_id', '', ro).value
        rate = self.declare_parameter('repeat_rate', 10.0, ParameterDescriptor(
            read_only=True, description='re-send the command at this rate [Hz]; 0 = only on '
            'key presses')).value
        self.state = TeleopState(speed=float(speed), turn=float(turn))
        self.pub = self.create_publisher(TwistStamped if self.stamped else Twist, 'cmd_vel',
                                         QoSProfile(depth=10))
        if rate > 0.0:
            self.create_timer(1.0 / rate, self.publish)

    def on_key(self, key: str) -> bool:
        """Apply one key, publish, and return whether to quit."""
        old = self.state
        self.state, quit_ = apply_key(self.state, key)
        self.publish()
        if (self.state.speed, self.state.turn) != (old.speed, old.turn):
            print(f'currently:\tspeed {self.state.speed:.3f}\tturn {self.state.turn:.3f}',
                  end='\r\n', flush=True)
        return quit_

    def publish(self) -> None:
        """Publish the current command."""
        v, w = twist_of(self.state)
        self.pub.publish(twist_msg(v, w, stamped=self.stamped, frame_id=self.frame_id,
                                   stamp_ns=self.get_clock().now().nanoseconds))


def _read_keys(node: TeleopKeyboard, stop: threading.Event) -> None:
    """Feed keys from stdin (raw mode on a terminal) to the node until quit or EOF."""
    fd = sys.stdin.fileno()
    settings = None
    if os.isatty(fd):
        import termios
        import tty
        settings = termios.tcgetattr(fd)
        tty.setraw(fd)
    try:
        while not stop.is_set():
            ready, _, _ = select.select([fd], [], [], 0.1)
            if not ready:
                continue
            data = os.read(fd, 1)
            if not data or node.on_key(data.decode(errors='ignore')):
                break
    finally:
        if settings is not None:
            import termios
            termios.tcsetattr(fd, termios.TCSADRAIN, settings)
        stop.set()


def main(args: Sequence[str] | None = None) -> int:
    """Run ``teleop_keyboard``: keys from the terminal, Ctrl-C (or q on EOF) to quit."""
    return run('teleop_keyboard', args, _start)


def _start(_options: None) -> Spin:
    node = TeleopKeyboard()
    print(HELP, flush=True)
    stop = threading.Event()
    threading.Thread(target=_read_keys, args=(node, stop), daemon=True).start()

    def leave_stopped(ending: Ending) -> None:
        stop.set()
        if node.context.ok():
            node.on_key(' ')  # leave the robot stopped
    return Spin([node], threads=1, until=stop.is_set, on_exit=leave_stopped)


if __name__ == '__main__':
    raise SystemExit(main())
