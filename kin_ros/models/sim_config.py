"""The simulators' parameters, written once: specs, validation and the docs table (no rclpy).

Each ``ParamSpec`` holds a parameter's name, default (whose type is the parameter's type),
bounds, choices, unit and meaning. From these specs follow the ROS parameter descriptors
(``kin_ros.nodes.sim_base``), the validation of every value at start-up and at run time
(``ParamSpec.check``, used by the config dataclasses below) and the parameter tables of
``docs/simulators.md`` (``markdown_table``; ``test/core/test_models_sim_config.py`` checks the
file against it; ``docs_text()`` returns the three tables with the markers around them).
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Any, Mapping, Sequence

from kin_ros.models.integrators import METHODS, Pose2D
from kin_ros.models.limits import SpeedLimits

__all__ = [
    'ParamSpec', 'COMMON_PARAMETERS', 'DIFF_DRIVE_PARAMETERS', 'ACKERMANN_PARAMETERS',
    'LIMIT_FIELDS', 'CMD_MODES', 'MotionConfig', 'SteeringConfig', 'CommonConfig',
    'frame_prefix', 'markdown_table', 'spec_table', 'DOCS_TABLES', 'docs_block', 'docs_text',
]

NAN = math.nan
LIMIT_FIELDS = ('max_velocity', 'min_velocity', 'max_acceleration', 'max_deceleration',
                'max_jerk')
CMD_MODES = ('yaw_rate', 'steering_angle')

# Rules beyond [low, high] and choices; each has the text the docs table shows.
_RULES = {
    '': '',
    'finite': 'finite',              # every element finite (arrays)
    'variances': '>= 0',             # every element finite and >= 0 (covariance diagonals)
    'limit': 'finite or NaN',        # a speed limit: NaN = off, inf refused
    'limit_positive': '> 0 or NaN',  # the same and > 0
    'limit_nonzero': '!= 0 or NaN',  # the same and != 0 (the sign is ignored)
    'positive_or_nan': '> 0 or NaN',
}


@dataclass(frozen=True)
class ParamSpec:
    """One ROS parameter: name, default (its type is the parameter's type), bounds, meaning.

    ``low``/``high`` bound a number (inclusive); ``choices`` a string; ``rule`` names a
    further constraint (see ``_RULES``); ``length`` is the length of an array parameter.
    """

    name: str
    default: Any
    description: str
    low: float | None = None
    high: float | None = None
    read_only: bool = False
    choices: tuple[str, ...] = ()
    unit: str = ''
    rule: str = ''
    length: int | None = None

    def __post_init__(self) -> None:
        if self.rule not in _RULES:
            raise ValueError(f'{self.name}: unknown rule {self.rule!r}')

    @property
    def type_name(self) -> str:
        """Return the ROS type: bool, integer, double, string or double[N]."""
        d = self.default
        if isinstance(d, bool):
            return 'bool'
        if isinstance(d, int):
            return 'integer'
        if isinstance(d, float):
            return 'double'
        if isinstance(d, list):
            return f'double[{len(d)}]'
        return 'string'

    def coerce(self, value: Any) -> Any:
        """Turn YAML ints into floats where the parameter is a double (or double array)."""
        if isinstance(self.default, float) and isinstance(value, int) \
                and not isinstance(value, bool):
            return float(value)
        if isinstance(self.default, list) and self.default \
                and isinstance(self.default[0], float) and isinstance(value, (list, tuple)):
            return [float(v) for v in value]
        return value

    def check(self, value: Any) -> Any:
        """Return ``value`` as the parameter's Python type if it is allowed; else ValueError.

        The message names the parameter and the allowed values.
        """
        name = self.name
        if self.choices:
            if value not in self.choices:
                raise ValueError(f'{name} must be one of {self.choices}, not {value!r}')
            return str(value)
        if isinstance(self.default, bool):
            return bool(value)
        if isinstance(self.default, str):
            return str(value)
        if isinstance(self.default, list):
            values = tuple(float(v) for v in value)
            if len(values) != len(self.default) or not all(math.isfinite(v) for v in values):
                raise ValueError(f'{name} needs {len(self.default)} finite numbers, got '
                                 f'{list(values)}')
            if self.rule == 'variances' and any(v < 0.0 for v in values):
                raise ValueError(f'{name}: variances must be >= 0, got {list(values)}')
            return values
        number = int(value) if isinstance(self.default, int) else float(value)
        unit = f' {self.unit}' if self.unit else ''
        if self.low is not None and not self.low <= number <= self.high:
            raise ValueError(f'{name} must be in [{self.low:g}, {self.high:g}]{unit}, not '
                             f'{number}')
        rule = self.rule
        if rule.startswith('limit'):
            if math.isinf(number):
                raise ValueError(f'{name} = {number}: use NaN for no limit')
            if rule == 'limit_positive' and number <= 0.0:
                raise ValueError(f'{name} must be > 0 or NaN, got {number}')
            if rule == 'limit_nonzero' and number == 0.0:
                raise ValueError(f'{name} = 0 would freeze the channel: use NaN for no limit')
        elif rule == 'positive_or_nan' and not (
                math.isnan(number) or (math.isfinite(number) and number > 0.0)):
            raise ValueError(f'{name} must be > 0{unit} or NaN, not {number}')
        return number

    def range_text(self) -> str:
        """Return the docs table's 'range / choices' cell."""
        if self.choices:
            return '; '.join(self.choices)
        parts = []
        if self.low is not None and isinstance(self.default, int):
            parts.append(f'[{self.low}, {self.high}]')
        elif self.low is not None:
            parts.append(f'[{self.low:g}, {self.high:g}]')
        if _RULES[self.rule]:
            parts.append(_RULES[self.rule])
        return ', '.join(parts)

    def default_text(self) -> str:
        """Return the docs table's default cell (YAML-like: ``false``, ``NaN``, quoted text)."""
        d = self.default
        if isinstance(d, bool):
            return f'`{str(d).lower()}`'
        if isinstance(d, float) and math.isnan(d):
            return '`NaN`'
        if isinstance(d, str):
            return f"`'{d}'`"
        return f'`{d}`'

    def meaning_text(self) -> str:
        """Return the description, with the unit in brackets."""
        return self.description + (f' [{self.unit}]' if self.unit else '')


def _limit_specs(channel: str, unit: str) -> list[ParamSpec]:
    """Return the five ``SpeedLimits`` parameters of one command channel (``linear.x``...)."""
    words = {
        'max_velocity': ('maximum velocity; NaN = no limit', unit, 'limit'),
        'min_velocity': ('minimum velocity (usually <= 0); NaN = no limit', unit, 'limit'),
        'max_acceleration': ('how fast the speed magnitude may grow; NaN = no limit',
                             unit + '^2', 'limit_positive'),
        'max_deceleration': ('how fast the speed magnitude may shrink (sign ignored); NaN = '
                             'no limit', unit + '^2', 'limit_nonzero'),
        'max_jerk': ('maximum change of acceleration; NaN = no limit', unit + '^3',
                     'limit_positive'),
    }
    return [ParamSpec(f'{channel}.{f}', NAN, f'{channel}: {words[f][0]}', unit=words[f][1],
                      rule=words[f][2]) for f in LIMIT_FIELDS]


_DIAG = [0.001, 0.001, 0.001, 0.001, 0.001, 0.01]

#: Parameters of both simulators, in the order of the docs table.
COMMON_PARAMETERS: tuple[ParamSpec, ...] = (
    ParamSpec('publish_rate', 50.0, 'simulation steps and odometry messages per wall-clock '
              'second', 1.0, 1000.0, read_only=True, unit='Hz'),
    ParamSpec('integration', 'exact', 'pose integrator of odom', choices=METHODS),
    ParamSpec('realtime_priority', 0, 'SCHED_FIFO priority of the thread that steps, for '
              "steady periods on a busy machine (as ros2_control's thread_priority); 0 = "
              'normal scheduling. Needs CAP_SYS_NICE or ulimit -r >= it, else a warning and '
              'normal scheduling', 0, 99, read_only=True),
    ParamSpec('cmd_vel_timeout', 0.5, 'brake to zero (through the deceleration limits) when '
              'no command came for this long; 0 disables', 0.0, 3600.0, unit='s'),
    ParamSpec('use_stamped_vel', False, 'subscribe geometry_msgs/TwistStamped instead of '
              'Twist', read_only=True),
    ParamSpec('enable_odom_tf', True, 'broadcast odom -> base_link on /tf'),
    ParamSpec('odom_frame_id', 'odom', 'odometry frame (before the prefix)', read_only=True),
    ParamSpec('base_frame_id', 'base_link', 'robot body frame (before the prefix)',
              read_only=True),
    ParamSpec('tf_frame_prefix_enable', True, 'prefix frame and joint names', read_only=True),
    ParamSpec('tf_frame_prefix', '', 'prefix of frame and joint names; empty = the node '
              "namespace ('/robot1' -> 'robot1/', none in the root namespace)",
              read_only=True),
    ParamSpec('initial_pose', [0.0, 0.0, 0.0], 'start pose [x, y, yaw] in the odometry '
              'frame; ~/reset returns here', unit='m, m, rad', rule='finite'),
    ParamSpec('pose_covariance_diagonal', list(_DIAG), 'diagonal of the odometry pose '
              'covariance (x, y, z, roll, pitch, yaw)', unit='m^2, rad^2', rule='variances'),
    ParamSpec('twist_covariance_diagonal', list(_DIAG), 'diagonal of the odometry twist '
              'covariance (vx, vy, vz, wx, wy, wz)', unit='(m/s)^2, (rad/s)^2',
              rule='variances'),
    ParamSpec('odom_noise.slip_stddev', 0.0, 'wheel slip: standard deviation of the relative '
              'speed error per wheel (Ackermann: of speed and steering); > 0 also publishes '
              'ground_truth', 0.0, 1.0, read_only=True),
    ParamSpec('odom_noise.seed', 0, 'seed of the slip noise (same seed, same run)', 0,
              2 ** 31 - 1, read_only=True),
    ParamSpec('publish_clock', False, 'the simulator owns time: publishes /clock, runs at '
              'speed_factor (do not also set use_sim_time on it)', read_only=True),
    ParamSpec('speed_factor', 1.0, 'simulated seconds per wall-clock second (with '
              'publish_clock)', 0.01, 1000.0, read_only=True),
    ParamSpec('publish_path', False, 'publish a nav_msgs/Path trail of recent poses on path'),
    ParamSpec('path_length', 500, 'number of poses kept in the path trail', 2, 100000),
    ParamSpec('publish_markers', False, 'publish a MarkerArray of footprint and wheels on '
              'markers'),
    *_limit_specs('linear.x', 'm/s'),
    *_limit_specs('angular.z', 'rad/s'),
)

#: Parameters of ``diff_drive_sim`` only.
DIFF_DRIVE_PARAMETERS: tuple[ParamSpec, ...] = (
    ParamSpec('wheel_radius', 0.05, 'wheel radius R', 1e-4, 100.0, read_only=True, unit='m'),
    ParamSpec('wheel_separation', 0.15, 'distance L between the left and right wheels',
              1e-4, 100.0, read_only=True, unit='m'),
    ParamSpec('wheel_separation_multiplier', 1.0, 'effective track / wheel_separation; '
              '!= 1 makes a SkidSteer (> 1 models skid steer)', 0.1, 10.0, read_only=True),
)

#: Parameters of ``ackermann_sim`` only.
ACKERMANN_PARAMETERS: tuple[ParamSpec, ...] = (
    ParamSpec('wheelbase', 0.26, 'distance L between the front and rear axles', 1e-3, 100.0,
              read_only=True, unit='m'),
    ParamSpec('track_width', 0.2, 'distance between the left and right wheels', 1e-3, 100.0,
              read_only=True, unit='m'),
    ParamSpec('wheel_radius', 0.05, 'wheel radius (for the wheel joints)', 1e-4, 100.0,
              read_only=True, unit='m'),
    ParamSpec('max_steering_angle', 0.5, 'limit of the (bicycle) steering angle', 0.01, 1.5,
              read_only=True, unit='rad'),
    ParamSpec('max_steering_rate', NAN, 'fastest steering change; NaN = instant',
              unit='rad/s', rule='positive_or_nan'),
    ParamSpec('cmd_mode', 'yaw_rate', 'meaning of cmd_vel angular.z: the yaw rate (rad/s, '
              'steered for, clamped, yaw rate recomputed) or the steering angle (rad, clamped)',
              choices=CMD_MODES),
)


def spec_table(specs: Sequence[ParamSpec]) -> dict[str, ParamSpec]:
    """Return the specs by name."""
    return {s.name: s for s in specs}


_COMMON = spec_table(COMMON_PARAMETERS)
_ACKERMANN = spec_table(ACKERMANN_PARAMETERS)


def markdown_table(specs: Sequence[ParamSpec]) -> str:
    """Return the Markdown parameter table of ``specs`` (as in ``docs/simulators.md``)."""
    lines = ['| parameter | type | default | range / choices | read-only | meaning |',
             '|---|---|---|---|---|---|']
    for s in specs:
        lines.append(f'| `{s.name}` | {s.type_name} | {s.default_text()} | {s.range_text()} | '
                     f'{"yes" if s.read_only else ""} | {s.meaning_text()} |')
    return '\n'.join(lines)


def frame_prefix(enable: bool, prefix: str, namespace: str) -> str:
    """Return the prefix of frame/joint names ('' or ending in '/'), as ros2_controllers does."""
    if not enable:
        return ''
    text = prefix if prefix else namespace
    text = text.strip('/')
    return text + '/' if text else ''


def _limits(channel: str, values: Mapping[str, float]) -> SpeedLimits:
    kwargs = {f: values[f'{channel}.{f}'] for f in LIMIT_FIELDS}
    try:
        return SpeedLimits(**kwargs)
    except ValueError as err:
        raise ValueError(f'{channel}: {err}') from None


@dataclass(frozen=True)
class MotionConfig:
    """What a pure simulator needs: integrator, command timeout, start pose, limits, noise.

    ``cmd_vel_timeout`` in seconds (0 disables), ``initial_pose`` (x m, y m, yaw rad) in the
    odometry frame, ``linear`` limits of the forward speed (m/s...), ``angular`` of the yaw
    rate (rad/s...), ``slip_stddev`` the relative wheel-slip standard deviation.
    """

    integration: str = 'exact'
    cmd_vel_timeout: float = 0.5
    initial_pose: Pose2D = Pose2D(0.0, 0.0, 0.0)
    linear: SpeedLimits = field(default_factory=SpeedLimits)
    angular: SpeedLimits = field(default_factory=SpeedLimits)
    slip_stddev: float = 0.0
    noise_seed: int = 0

    def __post_init__(self) -> None:
        _COMMON['integration'].check(self.integration)
        _COMMON['cmd_vel_timeout'].check(self.cmd_vel_timeout)
        object.__setattr__(self, 'initial_pose',
                           Pose2D(*_COMMON['initial_pose'].check(self.initial_pose)))
        _COMMON['odom_noise.slip_stddev'].check(self.slip_stddev)
        _COMMON['odom_noise.seed'].check(self.noise_seed)


@dataclass(frozen=True)
class SteeringConfig:
    """The Ackermann car's run-time settings.

    ``max_steering_rate``: the fastest steering change (rad/s, NaN = instant); ``cmd_mode``:
    the meaning of ``angular.z`` (``'yaw_rate'``: rad/s; ``'steering_angle'``: rad).
    """

    max_steering_rate: float = NAN
    cmd_mode: str = 'yaw_rate'

    def __post_init__(self) -> None:
        _ACKERMANN['max_steering_rate'].check(self.max_steering_rate)
        _ACKERMANN['cmd_mode'].check(self.cmd_mode)

    @classmethod
    def from_values(cls, values: Mapping[str, Any]) -> 'SteeringConfig':
        """Build from parameter values (raises ValueError naming the parameter)."""
        return cls(float(values['max_steering_rate']), str(values['cmd_mode']))


@dataclass(frozen=True)
class CommonConfig:
    """Validated values of the parameters every simulator has (see ``COMMON_PARAMETERS``).

    ``motion`` is what the pure simulator receives; the rest is the node's wiring: frame
    names (prefixed), covariance diagonals, clock, path, markers and the stepping thread's
    real-time priority (0: normal scheduling).
    """

    publish_rate: float
    realtime_priority: int
    use_stamped_vel: bool
    enable_odom_tf: bool
    odom_frame: str
    base_frame: str
    prefix: str
    pose_covariance: tuple[float, ...]
    twist_covariance: tuple[float, ...]
    publish_clock: bool
    speed_factor: float
    publish_path: bool
    path_length: int
    publish_markers: bool
    motion: MotionConfig = field(default_factory=MotionConfig)

    @classmethod
    def from_values(cls, values: Mapping[str, Any], namespace: str) -> 'CommonConfig':
        """Build and validate the config from parameter values (raises ValueError).

        Every value is checked by its spec (``COMMON_PARAMETERS``), in table order.
        """
        v = {s.name: s.check(values[s.name]) for s in COMMON_PARAMETERS}
        odom, base = v['odom_frame_id'], v['base_frame_id']
        if not odom or not base or odom == base:
            raise ValueError(f'odom_frame_id {odom!r} and base_frame_id {base!r} must be '
                             'non-empty and differ')
        prefix = frame_prefix(v['tf_frame_prefix_enable'], v['tf_frame_prefix'], namespace)
        motion = MotionConfig(
            integration=v['integration'], cmd_vel_timeout=v['cmd_vel_timeout'],
            initial_pose=Pose2D(*v['initial_pose']), linear=_limits('linear.x', v),
            angular=_limits('angular.z', v), slip_stddev=v['odom_noise.slip_stddev'],
            noise_seed=v['odom_noise.seed'])
        return cls(
            publish_rate=v['publish_rate'], realtime_priority=v['realtime_priority'],
            use_stamped_vel=v['use_stamped_vel'],
            enable_odom_tf=v['enable_odom_tf'], odom_frame=prefix + odom.lstrip('/'),
            base_frame=prefix + base.lstrip('/'), prefix=prefix,
            pose_covariance=v['pose_covariance_diagonal'],
            twist_covariance=v['twist_covariance_diagonal'],
            publish_clock=v['publish_clock'], speed_factor=v['speed_factor'],
            publish_path=v['publish_path'], path_length=v['path_length'],
            publish_markers=v['publish_markers'], motion=motion)


#: The tables of ``docs/simulators.md``: the title in their opening marker, the specs.
DOCS_TABLES: tuple[tuple[str, tuple[ParamSpec, ...]], ...] = (
    ('both simulators', COMMON_PARAMETERS),
    ('diff_drive_sim', DIFF_DRIVE_PARAMETERS),
    ('ackermann_sim', ACKERMANN_PARAMETERS),
)


def docs_block(title: str, specs: Sequence[ParamSpec]) -> str:
    """Return one docs table between its markers ``<!-- parameters: title -->``..."""
    return f'<!-- parameters: {title} -->\n{markdown_table(specs)}\n<!-- end of parameters -->'


def docs_text() -> str:
    """Return every docs table with its markers (paste into ``docs/simulators.md``)."""
    return '\n\n'.join(docs_block(title, specs) for title, specs in DOCS_TABLES)
