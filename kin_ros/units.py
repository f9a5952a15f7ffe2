"""The one rule for each measured quantity kin_ros prints: rates and byte sizes.

Imports nothing of kin_ros, so every layer (the tree's frames YAML, ``bag info``, the
recorder's progress) prints the same figure for the same data.
"""

from __future__ import annotations

#: tf2's floor for the span of a rate estimate (``allFramesAsYAML``): 100 us, in nanoseconds.
RATE_SPAN_FLOOR_NS = 100_000

_BYTE_UNITS = ('B', 'KiB', 'MiB', 'GiB', 'TiB', 'PiB')


def rate_hz(count: int, span_ns: int) -> float:
    """Mean rate (Hz) of ``count`` samples whose stamps span ``span_ns`` nanoseconds.

    tf2's rule (``BufferCore::allFramesAsYAML``): samples over the span, the span at least
    100 us, so one sample reads as 10000 Hz; no samples read as 0.
    """
    if count <= 0:
        return 0.0
    return count * 1e9 / max(int(span_ns), RATE_SPAN_FLOOR_NS)


def format_bytes(n: float) -> str:
    """``n`` bytes in binary units as ros2 prints sizes: ``512 B``, ``1.5 KiB``, ``3.2 GiB``."""
    n = float(n)
    for unit in _BYTE_UNITS[:-1]:
        if abs(n) < 1024:
            return f'{n:.0f} {unit}' if unit == 'B' else f'{n:.1f} {unit}'
        n /= 1024
    return f'{n:.1f} {_BYTE_UNITS[-1]}'
