"""A fleet over DDS across network namespaces: two shards and a recorder, three 'machines'.

Three network namespaces on one bridge (a veth pair from each shard's namespace to the
recorder's, addresses in 10.213.28.0/24 that exist only inside them), DDS discovery over it
with ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``. Shard 1 owns ``/clock``; shard 2 steps on it.
``mcap_record -a`` in the third namespace must hold every message of every robot's topics
from its first one on: the publication sequence numbers are consecutive and end at the
count each shard says it published. Skips (saying why) where namespaces cannot be made.
"""

import bisect
import json
import os
from pathlib import Path
import shutil
import subprocess
import sys
import time

from fleet_helpers import FLEET_YAML, recorded_sequences, wait_recorder_settled
import pytest

from conftest import wait_for

SUBNET = '10.213.28'
ROBOTS = ('d0', 'd1', 'd2', 'c0')


def _ip(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(['ip', *args], capture_output=True, text=True, timeout=20)


@pytest.fixture
def netns():
    """Make namespaces A, B (shards) and C (recorder, with the bridge); remove them after."""
    if shutil.which('ip') is None:
        pytest.skip('no `ip` command (iproute2) to make network namespaces')
    tag = f'{os.getpid() % 100000}'
    names = [f'k28a{tag}', f'k28b{tag}', f'k28c{tag}']
    made: list[str] = []

    def ok(*args: str) -> None:
        result = _ip(*args)
        if result.returncode != 0:
            raise RuntimeError(f'ip {" ".join(args)}: {result.stderr.strip()}')
    try:
        for name in names:
            result = _ip('netns', 'add', name)
            if result.returncode != 0:
                pytest.skip(f'cannot make a network namespace: {result.stderr.strip()}')
            made.append(name)
            ok('-n', name, 'link', 'set', 'lo', 'up')
        a, b, c = names
        ok('-n', c, 'link', 'add', 'br0', 'type', 'bridge', 'mcast_snooping', '0')
        ok('-n', c, 'addr', 'add', f'{SUBNET}.3/24', 'dev', 'br0')
        ok('-n', c, 'link', 'set', 'br0', 'up')
        ok('-n', c, 'route', 'add', '224.0.0.0/4', 'dev', 'br0')
        for k, ns in enumerate((a, b), 1):
            inner, outer = f'k28i{k}{tag}'[:15], f'k28o{k}{tag}'[:15]
            ok('link', 'add', inner, 'type', 'veth', 'peer', 'name', outer)
            ok('link', 'set', inner, 'netns', ns)
            ok('link', 'set', outer, 'netns', c)
            ok('-n', ns, 'addr', 'add', f'{SUBNET}.{k}/24', 'dev', inner)
            ok('-n', ns, 'link', 'set', inner, 'up')
            ok('-n', ns, 'route', 'add', '224.0.0.0/4', 'dev', inner)
            ok('-n', c, 'link', 'set', outer, 'master', 'br0')
            ok('-n', c, 'link', 'set', outer, 'up')
        reached = _udp_reaches(a, b, f'{SUBNET}.2')
        if reached is not True:
            pytest.skip(f'the namespaces cannot reach each other over UDP: {reached}')
        yield names
    except RuntimeError as err:
        pytest.skip(f'cannot wire the network namespaces: {err}')
    finally:
        for name in made:
            _ip('netns', 'del', name)


def _udp_reaches(src: str, dst: str, address: str) -> bool | str:
    """Send a UDP datagram from namespace ``src`` to ``address`` in ``dst``; True if it came."""
    receiver = subprocess.Popen(
        ['ip', 'netns', 'exec', dst, sys.executable, '-c',
         'import socket; s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM); '
         f's.bind(("{address}", 47428)); s.settimeout(10); print(s.recv(16).decode())'],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        for _ in range(50):
            subprocess.run(['ip', 'netns', 'exec', src, sys.executable, '-c',
                            'import socket; socket.socket(socket.AF_INET, socket.SOCK_DGRAM)'
                            f'.sendto(b"kin_ros", ("{address}", 47428))'],
                           capture_output=True, timeout=20)
            if receiver.poll() is not None:
                break
            time.sleep(0.1)
        out, err = receiver.communicate(timeout=15)
    except subprocess.TimeoutExpired:
        receiver.kill()
        return 'no answer'
    return True if out.strip() == 'kin_ros' else (err.strip().splitlines() or ['nothing'])[-1]


def _in(ns: str, args: list) -> list:
    return ['ip', 'netns', 'exec', ns, 'env', 'ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET',
            *[str(a) for a in args]]


def test_shards_and_recorder_in_three_network_namespaces(netns, spawn, tmp_path):
    a, b, c = netns
    config = tmp_path / 'fleet.yaml'
    config.write_text(FLEET_YAML)
    bag = tmp_path / 'bag'
    recorder = spawn(_in(c, [sys.executable, '-m', 'kin_ros.nodes.mcap_record', '-a',
                             '-o', bag]), name='recorder')
    shards = [spawn(_in(ns, [sys.executable, '-m', 'kin_ros.nodes.bringup', config,
                             '--shard', f'{k}/2', '--counts', tmp_path / f'counts{k}.json']),
                    name=f'shard{k}') for k, ns in ((1, a), (2, b))]
    topics = [f'/{r}/odom' for r in ROBOTS] + [f'/{r}/joint_states' for r in ROBOTS]

    def recording_all() -> bool:
        log = spawn.output(recorder)
        return all(f'{t} ' in log.split('total')[-2] for t in topics) if 'total' in log \
            else False
    assert wait_for(recording_all, timeout=90.0), spawn.output(recorder)[-3000:]
    time.sleep(3.0)
    for proc in shards:
        assert spawn.stop(proc) == 0, spawn.output(proc)[-2000:]
    published: dict[str, int] = {}
    for k in (1, 2):
        published.update(json.loads((tmp_path / f'counts{k}.json').read_text()))
    wait_recorder_settled(lambda: spawn.output(recorder), topics, timeout=30.0)
    assert spawn.stop(recorder) == 0, spawn.output(recorder)[-2000:]
    sequences = recorded_sequences(bag)
    for topic in topics:
        seq = sequences.get(topic, [])
        assert len(seq) > 50, (topic, len(seq))
        assert sorted(seq) == list(range(seq[0], seq[0] + len(seq))), f'{topic}: gaps'
        assert max(seq) == published[topic], (topic, max(seq), published[topic])
    # Shard 2's robots (d2, c0) stepped on shard 1's /clock, across the namespaces.
    counts1, counts2 = (json.loads((tmp_path / f'counts{k}.json').read_text()) for k in (1, 2))
    assert counts2['/clock'] == 0 and counts1['/clock'] > 50
    clock = sorted({_stamp(m.clock) for m in recorded_messages(bag, '/clock')})
    stamps = [_stamp(m.header.stamp) for m in recorded_messages(bag, '/c0/odom')]
    assert_stepped_on(stamps, clock)


def assert_stepped_on(stamps: list[int], clock: list[int]) -> None:
    """Every odometry stamp (ns) inside the recorded /clock's span is one of its ticks.

    The recorder may start /clock after a robot's odometry, and on a loaded host lose ticks of
    the reliable keep-last-10 /clock (a robot takes each tick it receives, best effort): a stamp
    may then fall in a hole of the recording, never between two consecutive recorded ticks.
    """
    assert len(clock) > 50, f'{len(clock)} /clock messages recorded'
    period = sorted(b - a for a, b in zip(clock, clock[1:]))[len(clock) // 2]
    ticks = set(clock)
    inside = [s for s in stamps if clock[0] <= s <= clock[-1]]
    assert len(inside) > 50, (len(stamps), len(inside), stamps[:3], clock[:3], clock[-3:])
    for s in inside:
        if s in ticks:
            continue
        i = bisect.bisect(clock, s)
        assert clock[i] - clock[i - 1] > period, (
            f'odometry stamp {s} between the consecutive ticks {clock[i - 1]} and {clock[i]}')


def _stamp(t) -> int:
    return t.sec * 1_000_000_000 + t.nanosec


def recorded_messages(bag: Path, topic: str) -> list:
    """Return the messages of ``topic`` in the bag, deserialised (rclpy)."""
    from mcap.reader import make_reader
    from rclpy.serialization import deserialize_message

    from kin_ros.interfaces.types import message_class
    out = []
    for path in sorted(bag.glob('*.mcap')):
        with open(path, 'rb') as f:
            for schema, _channel, message in make_reader(f).iter_messages(topics=[topic]):
                out.append(deserialize_message(message.data, message_class(schema.name)))
    return out
