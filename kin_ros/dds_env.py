"""Keep DDS on this machine and give a run a ROS domain of its own (no rclpy import).

Tests, benchmarks and the demo call ``local_ros_environment`` before anything starts rclpy;
subprocesses inherit the variables it sets through ``os.environ``.
"""

import atexit
import fcntl
import os
import random
import sys
from typing import IO

_LOCKS: list[IO[str]] = []

#: Domain ids whose Fast DDS ports stay below Linux's ephemeral range (32768..60999): ports are
#: 7400 + 250 * id + offsets, so ids 102..214 collide with ports the kernel hands out to other
#: sockets, and ids above 232 run past port 65535.
SAFE_DOMAIN_RANGES = ((0, 101), (215, 232))
#: The range the test sessions claim from (``test/conftest.py``).
TEST_DOMAIN_IDS = (1, 100)
#: The range benchmarks claim from: the top of 215..232, clear of the test range and of the ids
#: 215..221 kept for runs by hand.
BENCH_DOMAIN_IDS = (222, 232)


def claim_domain_id(first: int, last: int) -> int:
    """Lock a ROS domain id in ``first..last`` that no other process here holds.

    The range must lie inside one of ``SAFE_DOMAIN_RANGES`` (else ValueError). The lock
    (``/tmp/kin_ros_domain_<id>.lock``) is held until this process ends, so runs that overlap
    on one machine never share a domain.
    """
    if not any(lo <= first <= last <= hi for lo, hi in SAFE_DOMAIN_RANGES):
        raise ValueError(f'ROS domain ids {first}..{last}: use a range inside 0..101 or '
                         '215..232 (other ids put Fast DDS ports in the ephemeral range)')
    ids = list(range(first, last + 1))
    random.Random(os.getpid() ^ random.getrandbits(32)).shuffle(ids)
    for domain_id in ids:
        handle = open(f'/tmp/kin_ros_domain_{domain_id}.lock', 'w')
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        _LOCKS.append(handle)
        atexit.register(handle.close)
        return domain_id
    raise RuntimeError(f'no free ROS_DOMAIN_ID in {first}..{last} on this machine')


def local_ros_environment(domain_range: tuple[int, int] | None = None) -> None:
    """Set the variables every rclpy process of this project runs with.

    ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, ``RMW_IMPLEMENTATION`` (Fast DDS unless set),
    this interpreter's prefix on ``AMENT_PREFIX_PATH``; with ``domain_range``, a claimed
    ``ROS_DOMAIN_ID`` from it (replacing any inherited one).
    """
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
    prefix = sys.prefix
    paths = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    if prefix not in paths:
        os.environ['AMENT_PREFIX_PATH'] = os.pathsep.join([prefix] + paths)
    if domain_range is not None:
        os.environ['ROS_DOMAIN_ID'] = str(claim_domain_id(*domain_range))
