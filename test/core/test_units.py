"""The one rate rule and the one byte-size formatter (kin_ros.units)."""

from hypothesis import given
from hypothesis import strategies as st
import pytest

from kin_ros.units import format_bytes, rate_hz


def test_rate_is_samples_over_the_span_as_tf2():
    # 11 samples 10 Hz apart span 1 s: tf2 prints 11.000 for such a frame, not 10.
    assert rate_hz(11, 1_000_000_000) == pytest.approx(11.0)
    assert rate_hz(50, 2_000_000_000) == pytest.approx(25.0)


def test_one_sample_reads_through_the_100_us_floor():
    assert rate_hz(1, 0) == pytest.approx(10000.0)
    assert rate_hz(2, 50_000) == pytest.approx(20000.0)
    assert rate_hz(0, 5_000_000_000) == 0.0


@given(st.integers(1, 10**6), st.integers(100_000, 10**15))
def test_rate_times_span_gives_the_count_back(count, span_ns):
    assert rate_hz(count, span_ns) * span_ns / 1e9 == pytest.approx(count)


@pytest.mark.parametrize('n, text', [
    (0, '0 B'), (1023, '1023 B'), (1024, '1.0 KiB'), (1536, '1.5 KiB'),
    (5 * 1024**2, '5.0 MiB'), (3.25 * 1024**3, '3.2 GiB'), (2 * 1024**4, '2.0 TiB'),
    (4096 * 1024**5, '4096.0 PiB'),
])
def test_byte_sizes_in_binary_units(n, text):
    assert format_bytes(n) == text
