"""The one status line of the bag tools: the player's progress and the recorder's totals.

``StatusLine.show`` draws a line on a stream (stderr): rewritten in place on a terminal
(carriage return and erase), one line each time otherwise, so a log keeps every update. The
player's line is ``replay_line``, the recorder's ``record_line``; sizes are
``kin_ros.units.format_bytes``.
"""

from __future__ import annotations

import sys
import time
from typing import Callable, Mapping, TextIO

from kin_ros.units import format_bytes

__all__ = ['StatusLine', 'record_line', 'replay_line']

#: Seconds between two lines drawn (unless forced): on a terminal, and into a log.
TTY_PERIOD_S = 0.2
LOG_PERIOD_S = 1.0
BAR_WIDTH = 30


class StatusLine:
    """A status line on ``stream`` (default stderr), drawn at most every ``period_s`` seconds.

    ``period_s`` defaults to 0.2 s on a terminal and 1 s otherwise; ``now`` (s) is injectable.
    """

    def __init__(self, stream: TextIO | None = None, *, period_s: float | None = None,
                 now: Callable[[], float] = time.monotonic):
        """Draw nothing yet; ``tty`` says whether ``stream`` is a terminal."""
        self.stream = stream if stream is not None else sys.stderr
        isatty = getattr(self.stream, 'isatty', None)
        self.tty = bool(isatty and isatty())
        self.period_s = period_s if period_s is not None else (
            TTY_PERIOD_S if self.tty else LOG_PERIOD_S)
        self._now = now
        self._last: float | None = None
        self._open = False   # a line is drawn on the terminal and not ended

    def show(self, text: str, *, force: bool = False) -> bool:
        """Draw ``text`` unless one was drawn less than ``period_s`` ago; return if drawn."""
        now = self._now()
        if not force and self._last is not None and now - self._last < self.period_s:
            return False
        self._last = now
        if self.tty:
            self.stream.write('\r\x1b[2K' + text)
            self._open = True
        else:
            self.stream.write(text + '\n')
        self.stream.flush()
        return True

    def end(self) -> None:
        """End a line drawn in place (a newline on a terminal), so what follows starts clean."""
        if self._open:
            self.stream.write('\n')
            self.stream.flush()
            self._open = False


def replay_line(done_ns: int, total_ns: int, rate: float, count: int, paused: bool) -> str:
    """Return ``[####------]   1.50 / 3.00 s  x2.00  42 msgs  playing`` (times in seconds).

    ``done_ns`` is the recording time played since its start, clamped to ``[0, total_ns]``.
    """
    total = max(int(total_ns), 1)
    done = min(max(int(done_ns), 0), total)
    filled = BAR_WIDTH * done // total
    state = 'paused' if paused else 'playing'
    return (f'[{"#" * filled}{"-" * (BAR_WIDTH - filled)}] {done / 1e9:7.2f} / '
            f'{total / 1e9:.2f} s  x{rate:.2f}  {count} msgs  {state}')


def record_line(elapsed_s: float, topics: Mapping[str, tuple[int, int]]) -> str:
    """Return ``    2.0 s | /odom 40 msgs 3.1 KiB | total 3.1 KiB``.

    ``topics``: topic -> (messages, bytes) recorded; listed in name order.
    """
    parts = [f'{elapsed_s:7.1f} s']
    for name, (messages, size) in sorted(topics.items()):
        parts.append(f'{name} {messages} msgs {format_bytes(size)}')
    parts.append(f'total {format_bytes(sum(size for _, size in topics.values()))}')
    return ' | '.join(parts)
