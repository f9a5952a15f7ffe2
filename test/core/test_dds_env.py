"""ROS domain ids: only ranges whose Fast DDS ports stay out of Linux's ephemeral range."""

import os

import pytest

from kin_ros.dds_env import (
    BENCH_DOMAIN_IDS,
    SAFE_DOMAIN_RANGES,
    TEST_DOMAIN_IDS,
    claim_domain_id,
)


def _ports(domain_id: int) -> tuple[int, int]:
    """Fast DDS's lowest and highest default port of a domain (participants 0..50)."""
    base = 7400 + 250 * domain_id
    return base, base + 11 + 2 * 50


def test_safe_ranges_keep_ports_out_of_the_ephemeral_range():
    for lo, hi in SAFE_DOMAIN_RANGES:
        for domain_id in range(lo, hi + 1):
            first, last = _ports(domain_id)
            assert last < 32768 or 60999 < first, domain_id
            assert last <= 65535, domain_id
    assert _ports(102)[1] >= 32768 and _ports(214)[0] <= 60999  # the excluded ids collide


def test_test_and_benchmark_ranges_are_safe_and_apart():
    for lo, hi in (TEST_DOMAIN_IDS, BENCH_DOMAIN_IDS):
        assert any(a <= lo <= hi <= b for a, b in SAFE_DOMAIN_RANGES)
    assert TEST_DOMAIN_IDS[1] < BENCH_DOMAIN_IDS[0]
    assert BENCH_DOMAIN_IDS[0] > 221  # 215..221 are the ids for runs by hand


@pytest.mark.parametrize('first, last', [(101, 200), (150, 160), (230, 240), (-1, 5)])
def test_unsafe_range_is_refused(first, last):
    with pytest.raises(ValueError, match='0..101 or 215..232'):
        claim_domain_id(first, last)


def test_a_claimed_id_is_locked_and_not_given_twice():
    # This session already holds its own id (test/conftest.py): it is not free any more.
    held = int(os.environ['ROS_DOMAIN_ID'])
    assert TEST_DOMAIN_IDS[0] <= held <= TEST_DOMAIN_IDS[1]
    with pytest.raises(RuntimeError, match=f'no free ROS_DOMAIN_ID in {held}..{held}'):
        claim_domain_id(held, held)
