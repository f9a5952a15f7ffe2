"""Benchmark MCAP recording, reading and replay beside their bare floors, measured in this run.

Prints a Markdown section (measure | kin_ros | peer or floor | ratio | goal). Timings are
printed, never asserted. Goals:

- ``mcap_record`` keeps >= 90 % of a bare rclpy raw subscriber's receive rate, and loses
  nothing at a rate below it;
- ``read_messages`` within 1.2x of the bare ``mcap`` reader plus ``deserialize_message``;
- reading a file with one bad chunk in the middle costs <= 1.2x reading it
  undamaged, and salvages every message outside the bad chunk (``bench/mcap.py read`` runs
  only the reading rows);
- replay at ``--rate 1``: inter-message timing error within 2x of a bare sleep-until-deadline
  publishing loop; at full speed (``--rate 0``) within 1.5x of the bare reader plus ``publish``.

Processes talk over loopback DDS in ``ROS_DOMAIN_ID`` (unless set, one claimed in 222..232).
"""

import os
from pathlib import Path
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time

# This file is named mcap.py: keep its directory off the path, or it shadows the mcap package.
_HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or '.').resolve() != _HERE]
sys.path.insert(0, str(_HERE.parent))

BIN = Path(sys.executable).parent
ENV = dict(os.environ)
ENV.setdefault('AMENT_PREFIX_PATH', sys.prefix)
ENV.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
ENV.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
if 'ROS_DOMAIN_ID' not in ENV:
    from kin_ros.dds_env import BENCH_DOMAIN_IDS, claim_domain_id  # noqa: E402
    ENV['ROS_DOMAIN_ID'] = str(claim_domain_id(*BENCH_DOMAIN_IDS))
ENV['PYTHONUNBUFFERED'] = '1'
os.environ.update(ENV)

FLOOD = textwrap.dedent("""
    import struct, sys, time, rclpy
    from std_msgs.msg import String
    rate, seconds, wait = float(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3])
    rclpy.init()
    node = rclpy.create_node('bench_flood')
    pub = node.create_publisher(String, '/bench/flood', 1000)
    while pub.get_subscription_count() < wait:
        rclpy.spin_once(node, timeout_sec=0.05)
    time.sleep(1.0)
    msg = String()
    start = time.monotonic()
    i = 0
    period = 1.0 / rate if rate > 0 else 0.0
    while time.monotonic() - start < seconds:
        msg.data = f'{i:08d}' + 'x' * 40
        pub.publish(msg)
        i += 1
        if period:
            delay = start + i * period - time.monotonic()
            if delay > 0:
                time.sleep(delay)
    print('sent', i, flush=True)
    time.sleep(1.0)
    node.destroy_node()
    rclpy.try_shutdown()
""")

BARE_SUB = textwrap.dedent("""
    import sys, time, rclpy
    from rclpy.qos import QoSProfile
    from std_msgs.msg import String
    rclpy.init()
    node = rclpy.create_node('bench_bare_sub')
    times = []
    node.create_subscription(String, '/bench/flood', lambda d: times.append(time.monotonic()),
                             QoSProfile(depth=1000), raw=True)
    end = time.monotonic() + float(sys.argv[1])
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.1)
    span = times[-1] - times[0] if len(times) > 1 else float('nan')
    print('received', len(times), span, flush=True)
""")

BARE_PLAYER = textwrap.dedent("""
    import sys, time, rclpy
    from mcap.reader import make_reader
    from nav_msgs.msg import Odometry
    from rclpy.qos import QoSProfile
    path, mode = sys.argv[1], sys.argv[2]
    rclpy.init()
    node = rclpy.create_node('bench_bare_player')
    pub = node.create_publisher(Odometry, '/bench/odom', QoSProfile(depth=10))
    if mode == 'timed':
        while pub.get_subscription_count() < 1:
            rclpy.spin_once(node, timeout_sec=0.05)
    start = time.monotonic()
    with open(path, 'rb') as f:
        items = make_reader(f).iter_messages(topics=['/bench/odom'])
        if mode == 'timed':
            first = None
            for _, _, m in items:
                if first is None:
                    first, t0 = m.log_time, time.monotonic()
                delay = t0 + (m.log_time - first) / 1e9 - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                pub.publish(m.data)
        else:
            n = 0
            for _, _, m in items:
                pub.publish(m.data)
                n += 1
    print('elapsed', time.monotonic() - start, flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
""")


def _popen(args, **kw):
    return subprocess.Popen([str(a) for a in args], env=ENV, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True, **kw)


def _stop(proc, sig=signal.SIGINT, timeout=20.0) -> str:
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            pass
    try:
        out, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, _ = proc.communicate()
    return out


def _wait_until(predicate, timeout):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.05)
    return False


def _flood_and_record(rate: float, seconds: float, bag: Path) -> tuple[int, int, float]:
    """Record a flood with mcap_record; return (sent, recorded, recorded/s)."""
    from kin_ros.bag import read_messages
    rec = _popen([BIN / 'mcap_record', '-o', bag, '/bench/flood'])
    flood = _popen([sys.executable, '-c', FLOOD, rate, seconds, 1])
    out = flood.communicate(timeout=seconds + 60)[0]
    sent = int(re.search(r'sent (\d+)', out).group(1))
    time.sleep(1.0)
    _stop(rec)
    times = [t for _, _, t in read_messages(bag, raw=True)]
    span = (times[-1] - times[0]) / 1e9 if len(times) > 1 else float('nan')
    return sent, len(times), len(times) / span


def _bare_rate(seconds: float) -> tuple[float, int]:
    sub = _popen([sys.executable, '-c', BARE_SUB, seconds + 8])
    flood = _popen([sys.executable, '-c', FLOOD, 0, seconds, 1])
    flood.communicate(timeout=seconds + 60)
    out = sub.communicate(timeout=seconds + 60)[0]
    n, span = out.split('received')[1].split()[:2]
    return int(n) / float(span), int(n)


def make_source(path: Path, n: int, rate_hz: float) -> None:
    """Write ``n`` Odometry messages at ``rate_hz`` (exact log times) to ``path``."""
    from nav_msgs.msg import Odometry
    from rclpy.qos import QoSProfile
    from rclpy.serialization import serialize_message

    from kin_ros.bag import BagWriter
    from kin_ros.bag.qos_yaml import qos_to_dict
    with BagWriter(path) as w:
        w.add_topic('/bench/odom', 'nav_msgs/msg/Odometry', [qos_to_dict(QoSProfile(depth=10))])
        msg = Odometry()
        msg.header.frame_id = 'odom'
        for i in range(n):
            msg.pose.pose.position.x = float(i)
            t = 10**18 + round(i * 1e9 / rate_hz)
            w.write('/bench/odom', serialize_message(msg), t, t)


def read_speed(path: Path) -> tuple[float, float]:
    """Return (messages/s of read_messages, of the bare reader + deserialize_message)."""
    from mcap.reader import make_reader
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message

    from kin_ros.bag import read_messages

    def ours():
        return sum(1 for _ in read_messages(path))

    def bare():
        n = 0
        with open(path, 'rb') as f:
            for _, _, m in make_reader(f).iter_messages():
                deserialize_message(m.data, Odometry)
                n += 1
        return n

    best = {}
    for name, fn in (('ours', ours), ('bare', bare)) * 3:
        start = time.perf_counter()
        n = fn()
        rate = n / (time.perf_counter() - start)
        best[name] = max(best.get(name, 0.0), rate)
    return best['ours'], best['bare']


def damage_one_chunk(source: Path, out: Path) -> tuple[int, int]:
    """Copy ``source`` with one chunk in the middle damaged; return (total, outside it).

    One byte in the middle of the chunk's compressed data is flipped: its CRC (or its zstd
    frame) fails, so exactly that chunk is lost.
    """
    from kin_ros.bag.mcapfile import McapFile, Message
    data = bytearray(source.read_bytes())
    with McapFile(source) as mf:
        layout = mf.layout()
        ref = layout.chunks[len(layout.chunks) // 2]
        inside = sum(isinstance(r, Message) for r in mf.chunk_records(ref))
        total = layout.statistics.message_count
    data[ref.data_start + ref.data_len // 2] ^= 0x10
    out.write_bytes(bytes(data))
    return total, total - inside


def damaged_read(source: Path, tmp: Path) -> tuple[float, float, int, int, int]:
    """Return (CPU s to read undamaged, CPU s to read damaged, total, expected, salvaged)."""
    import warnings

    from kin_ros.bag import BagWarning, read_messages
    damaged = tmp / 'damaged.mcap'
    total, expected = damage_one_chunk(source, damaged)
    best = {}
    salvaged = 0
    for name, path in (('undamaged', source), ('damaged', damaged)) * 3:
        start = time.process_time()   # CPU time: the two reads compared, not the machine's load
        with warnings.catch_warnings():
            warnings.simplefilter('ignore', BagWarning)
            n = sum(1 for _ in read_messages(path))
        best[name] = min(best.get(name, float('inf')), time.process_time() - start)
        if name == 'damaged':
            salvaged = n
    return best['undamaged'], best['damaged'], total, expected, salvaged


def _gap_error_us(bag: Path, period_ns: int) -> float:
    from kin_ros.bag import read_messages
    times = [t for _, _, t in read_messages(bag, raw=True)]
    gaps = [b - a for a, b in zip(times, times[1:])]
    return statistics.mean(abs(g - period_ns) for g in gaps) / 1e3


def replay_timing(source: Path, tmp: Path, rate_hz: float) -> tuple[float, float]:
    """Return the mean |inter-arrival gap error| (us) of mcap_replay and the bare loop."""
    period = round(1e9 / rate_hz)
    errors = []
    for name, cmd in (('ours', [BIN / 'mcap_replay', source, '--wait-for-subscribers', '1',
                                '--no-progress']),
                      ('bare', [sys.executable, '-c', BARE_PLAYER, source, 'timed'])):
        bag = tmp / f'timing_{name}'
        rec = _popen([BIN / 'mcap_record', '-o', bag, '/bench/odom'])
        player = _popen(cmd)
        player.communicate(timeout=120)
        time.sleep(1.0)
        _stop(rec)
        errors.append(_gap_error_us(bag, period))
    return errors[0], errors[1]


def replay_full_speed(source: Path) -> tuple[float, float]:
    """Return the seconds mcap_replay --rate 0 and the bare reader + publish take."""
    ours = _popen([BIN / 'mcap_replay', source, '--rate', '0', '--no-progress'])
    out = ours.communicate(timeout=120)[0]
    t_ours = float(re.search(r'in ([0-9.]+) s', out).group(1))
    bare = _popen([sys.executable, '-c', BARE_PLAYER, source, 'fast'])
    out = bare.communicate(timeout=120)[0]
    t_bare = float(re.search(r'elapsed ([0-9.]+)', out).group(1))
    return t_ours, t_bare


def _read_rows(rows: list, tmp: Path, only_read: bool) -> None:
    """Append the reading rows: speed against the bare reader, one damaged chunk."""
    source = tmp / 'read.mcap'
    make_source(source, 50_000, 1000.0)
    ours, bare = read_speed(source)
    rows.append(('read_messages: Odometry msgs/s', f'{ours:,.0f}',
                 f'{bare:,.0f} (mcap reader + deserialize)', bare / ours, '<= 1.2'))
    t_good, t_bad, total, expected, salvaged = damaged_read(source, tmp)
    rows.append(('read_messages: one bad chunk in the middle of 50k (CPU s)', f'{t_bad:.3f}',
                 f'{t_good:.3f} (same file undamaged)', t_bad / t_good, '<= 1.2'))
    rows.append(('read_messages: salvaged from the damaged file',
                 f'{salvaged:,} of {total:,}', f'{expected:,} outside the bad chunk',
                 None, 'all outside it' + (' (met)' if salvaged == expected else
                                            ' (NOT MET)')))
    if only_read:
        rows.append(('(other rows skipped: `bench/mcap.py read`)', '-', '-', None, '-'))


def main(only_read: bool = False) -> None:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        if only_read:
            _read_rows(rows, tmp, only_read)
            _print(rows)
            return
        bare_rate, _ = _bare_rate(4.0)
        _, rec_n, rec_rate = _flood_and_record(0, 4.0, tmp / 'flood')
        rows.append(('record: small msgs received/s under a flood', f'{rec_rate:,.0f}',
                     f'{bare_rate:,.0f} (bare raw subscriber)', rec_rate / bare_rate,
                     '>= 0.9'))
        target = 0.8 * min(bare_rate, rec_rate * 1.25)
        sent, got, _ = _flood_and_record(target, 3.0, tmp / 'paced')
        rows.append((f'record: loss at {target:,.0f} msg/s (80 % of bare)',
                     f'{sent - got} of {sent} lost', 'bare: -', None, '0 lost'))

        _read_rows(rows, tmp, only_read)
        timed = tmp / 'timed.mcap'
        make_source(timed, 600, 200.0)
        e_ours, e_bare = replay_timing(timed, tmp, 200.0)
        rows.append(('replay --rate 1: mean gap error at 200 Hz (us)', f'{e_ours:,.0f}',
                     f'{e_bare:,.0f} (sleep-until-deadline loop)', e_ours / e_bare, '<= 2'))

        fast = tmp / 'fast.mcap'
        make_source(fast, 20_000, 1000.0)
        t_ours, t_bare = replay_full_speed(fast)
        rows.append(('replay --rate 0: 20k Odometry published (s)', f'{t_ours:.2f}',
                     f'{t_bare:.2f} (reader + publish)', t_ours / t_bare, '<= 1.5'))
    _print(rows)


def _print(rows: list) -> None:
    print('## MCAP\n')
    print('| measure | kin_ros | peer or floor | ratio | goal |')
    print('|---|---|---|---|---|')
    for measure, ours, peer, ratio, goal in rows:
        r = '-' if ratio is None else f'{ratio:.2f}'
        print(f'| {measure} | {ours} | {peer} | {r} | {goal} |')
    print('\nRatio: record kin_ros / bare (higher is better); read bare / kin_ros (the '
          'slowdown); replay kin_ros / bare error or time (lower is better).')


if __name__ == '__main__':
    main(only_read=sys.argv[1:] == ['read'])
