"""Pure helpers of the ``kin_ros`` commands: errors, close names, QoS flags, rate windows.

No rclpy here, so the statistics and the suggestions are tested with ROS blocked.
"""

from __future__ import annotations

import argparse
from collections import deque
import difflib
import math
import os
import sys
from typing import Iterable

__all__ = ['CommandError', 'add_qos_arguments', 'close_names', 'unknown', 'absolute_node_name',
           'split_node_name', 'HzWindow', 'BwWindow', 'format_bw', 'write_out']


class CommandError(Exception):
    """A failure the command reports in one line (exit status 1, as ros2cli)."""


def write_out(text: str) -> None:
    """Write ``text`` to stdout and flush it (a pipe sees each line as it is printed)."""
    sys.stdout.write(text)
    sys.stdout.flush()


def close_names(name: str, candidates: Iterable[str], n: int = 3) -> list[str]:
    """Return up to ``n`` existing names close to ``name``.

    The spelling-close ones first (difflib), then names with the same last part in another
    namespace (``/odom`` -> ``/robot1/odom``).
    """
    candidates = sorted(set(candidates))
    found = difflib.get_close_matches(name, candidates, n=n, cutoff=0.8)
    base = name.rstrip('/').rsplit('/', 1)[-1]
    for c in candidates:
        if len(found) >= n:
            break
        if c not in found and base and c.rstrip('/').rsplit('/', 1)[-1] == base:
            found.append(c)
    return found


def unknown(kind: str, name: str, candidates: Iterable[str]) -> CommandError:
    """Return the one-line error of an unknown topic or node, naming the close ones."""
    candidates = list(candidates)
    close = close_names(name, candidates)
    if close:
        hint = f" (did you mean {', '.join(close)}?)"
    elif candidates:
        hint = f' ({len(candidates)} {kind}s exist: `kin_ros {kind} list`)'
    else:
        domain = os.environ.get('ROS_DOMAIN_ID') or '0'
        hint = f' (no {kind}s found in ROS_DOMAIN_ID {domain}: is anything running?)'
    return CommandError(f"Unknown {kind} '{name}'{hint}")


def absolute_node_name(name: str) -> str:
    """Return ``/ns/name`` for ``ns/name`` or ``/ns/name`` (ros2node's get_absolute_node_name)."""
    return name if name.startswith('/') else '/' + name


def split_node_name(full_name: str) -> tuple[str, str]:
    """Return ``(namespace, name)`` of ``/ns/name`` (``('/', 'name')`` at the root)."""
    namespace, _, base = absolute_node_name(full_name).rpartition('/')
    return namespace or '/', base


class HzWindow:
    """``ros2 topic hz``'s statistics over the last ``size`` intervals between messages.

    ``add(t_ns)`` takes each message's receive time; a time before the first one (a ``/clock``
    reset) restarts the window. ``report()`` returns the line ``ros2 topic hz`` prints once
    per second of message time, or None when there is nothing new.
    """

    def __init__(self, size: int = 10000):
        if size < 1:
            raise ValueError(f'window must be >= 1, got {size}')
        self.deltas: deque[int] = deque(maxlen=size)
        self.t0 = -1
        self.tn = 0
        self.last_printed = 0
        self.count = 0

    def add(self, t_ns: int) -> None:
        """Record one message received at ``t_ns`` (integer nanoseconds)."""
        self.count += 1
        if self.t0 < 0 or self.t0 > t_ns:
            self.t0 = self.tn = t_ns
            self.deltas.clear()
            return
        self.deltas.append(t_ns - self.tn)
        self.tn = t_ns

    def stats(self) -> tuple[float, float, float, float, int] | None:
        """Return (rate Hz, min s, max s, std dev s, window) or None before two messages."""
        n = len(self.deltas)
        if n == 0:
            return None
        mean = sum(self.deltas) / n
        rate = 1e9 / mean if mean > 0 else 0.0
        std = math.sqrt(sum((d - mean) ** 2 for d in self.deltas) / n)
        return rate, min(self.deltas) * 1e-9, max(self.deltas) * 1e-9, std * 1e-9, n

    def report(self) -> str | None:
        """Return the ``average rate`` lines when a second of new messages came, else None."""
        if not self.deltas:
            return None
        if self.last_printed == 0:
            self.last_printed = self.tn
            return None
        if self.tn < self.last_printed + 1e9:
            return None
        self.last_printed = self.tn
        rate, low, high, std, n = self.stats()  # type: ignore[misc]
        return (f'average rate: {rate:.3f}\n\tmin: {low:.3f}s max: {high:.3f}s '
                f'std dev: {std:.5f}s window: {n}')


def _size(value: float, unit: str) -> str:
    if unit == 'B':
        return f'{value:.0f} B'
    if unit == 'KB':
        return f'{value / 1000:.2f} KB'
    return f'{value / 1e6:.2f} MB'


def format_bw(bytes_per_s: float, n: int, mean: float, low: float, high: float) -> str:
    """Return ``ros2 topic bw``'s two lines; the unit (B, KB, MB: powers of 1000) is the rate's."""
    unit = 'B' if bytes_per_s < 1000 else 'KB' if bytes_per_s < 1e6 else 'MB'
    return (f'{_size(bytes_per_s, unit)}/s from {n} messages\n\tMessage size mean: '
            f'{_size(mean, unit)} min: {_size(low, unit)} max: {_size(high, unit)}')


class BwWindow:
    """``ros2 topic bw``'s window: the sizes and receive times of the last ``size`` messages."""

    def __init__(self, size: int = 100):
        if size < 1:
            raise ValueError(f'window must be >= 1, got {size}')
        self.samples: deque[tuple[int, int]] = deque(maxlen=size)

    def add(self, t_ns: int, nbytes: int) -> None:
        """Record one message of ``nbytes`` serialized bytes received at ``t_ns``."""
        self.samples.append((t_ns, nbytes))

    def report(self, now_ns: int) -> str | None:
        """Return the bandwidth lines from the window to ``now_ns``, or None (< 2 messages)."""
        if len(self.samples) < 2:
            return None
        t0 = self.samples[0][0]
        if now_ns <= t0:
            self.samples.clear()
            return None
        sizes = [s for _, s in self.samples]
        total = sum(sizes)
        return format_bw(total / ((now_ns - t0) * 1e-9), len(sizes), total / len(sizes),
                         min(sizes), max(sizes))


# --- QoS flags (ros2cli's, parsed without rclpy) -------------------------------------------

PROFILE_CHOICES = ('default', 'system_default', 'sensor_data', 'services_default', 'parameters',
                   'parameter_events', 'action_status_default', 'best_available')
RELIABILITY_CHOICES = ('system_default', 'reliable', 'best_effort', 'best_available')
DURABILITY_CHOICES = ('system_default', 'transient_local', 'volatile', 'best_available')
HISTORY_CHOICES = ('system_default', 'keep_last', 'keep_all')


def add_qos_arguments(parser: argparse.ArgumentParser, verb: str, default_profile: str) -> None:
    """Add ros2cli's ``--qos-profile``, ``--qos-depth``, ``--qos-history``, ... options."""
    parser.add_argument('--qos-profile', choices=PROFILE_CHOICES, default=default_profile,
                        help=f'Quality of service preset profile to {verb} with '
                             f'(default: {default_profile})')
    parser.add_argument('--qos-depth', metavar='N', type=int, default=None,
                        help=f'Queue size setting to {verb} with (overrides the depth of '
                             '--qos-profile)')
    parser.add_argument('--qos-history', choices=HISTORY_CHOICES, default=None,
                        help=f'History of samples setting to {verb} with')
    parser.add_argument('--qos-reliability', choices=RELIABILITY_CHOICES, default=None,
                        help=f'Quality of service reliability setting to {verb} with '
                             '(default: what every publisher offers)' if verb == 'subscribe'
                        else f'Quality of service reliability setting to {verb} with')
    parser.add_argument('--qos-durability', choices=DURABILITY_CHOICES, default=None,
                        help=f'Quality of service durability setting to {verb} with')


class DelayWindow:
    """``ros2 topic delay``'s statistics: receive time minus ``header.stamp`` of each message.

    The first message (or the first after the clock went back) starts the window and adds no
    delay, as ros2cli; the window keeps the last ``size`` delays (integer nanoseconds).
    """

    def __init__(self, size: int = 10000):
        if size < 1:
            raise ValueError(f'window must be >= 1, got {size}')
        self.delays: deque[int] = deque(maxlen=size)
        self.t0 = -1
        self.tn = 0
        self.last_reported = 0

    def add(self, now_ns: int, stamp_ns: int) -> None:
        """Record one message received at ``now_ns`` with ``header.stamp`` ``stamp_ns``."""
        if now_ns == 0:   # the clock reset
            self.delays.clear()
            return
        if self.t0 < 0 or self.t0 > now_ns:
            self.t0 = self.tn = now_ns
            self.delays.clear()
            return
        self.delays.append(now_ns - stamp_ns)
        self.tn = now_ns

    def report(self) -> str | None:
        """Return ros2cli's ``average delay`` lines, ``no new messages``, or None (no delays)."""
        if not self.delays:
            return None
        if self.tn == self.last_reported:
            return 'no new messages'
        self.last_reported = self.tn
        n = len(self.delays)
        mean = sum(self.delays) / n
        std = math.sqrt(sum((d - mean) ** 2 for d in self.delays) / n)
        return ('average delay: %.3f\n\tmin: %.3fs max: %.3fs std dev: %.5fs window: %s'
                % (mean * 1e-9, min(self.delays) * 1e-9, max(self.delays) * 1e-9, std * 1e-9,
                   n))


def finite_positive(text: str, what: str = 'value', minimum: float = 0.0,
                    maximum: float = float('inf')) -> float:
    """Return ``text`` as a finite number ``minimum < x <= maximum``; ValueError naming it."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise ValueError(f'{what} {text!r} is not a number') from None
    if not math.isfinite(value) or value <= 0:
        raise ValueError(f'{what} must be a finite positive number, got {text}')
    if value < minimum or value > maximum:
        raise ValueError(f'{what} must be between {minimum:g} and {maximum:g}, got {text}')
    return value
