"""Load: record 5,000 messages/s and check every one arrived; 100 frames at 100 Hz into a listener.

The recording test runs shortened in ``make test`` (3 s) and for 60 s in ``make soak``; the
listener run exists only as a soak (10 minutes of stamped time). Durations scale with
``KIN_ROS_SOAK_SCALE`` (``bench/reliability.py`` runs them shortened).
"""

from pathlib import Path
import re
import signal
import sys
import time
import warnings

import pytest

from kin_ros.bag import BagWarning, read_messages, summary

from conftest import wait_for
from procs import executable
from reliability_log import SCALE, record

# Publishes `topics` std_msgs/String topics, each message carrying '<topic index> <sequence>',
# at `rate` messages per second in total, for `duration` seconds; prints what it sent.
LOAD = r"""
import sys, time, rclpy
from rclpy.duration import Duration
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
duration, rate, topics = float(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3])
rclpy.init()
node = rclpy.create_node('load_publisher')
qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
pubs = [node.create_publisher(String, f'/load/t{i}', qos) for i in range(topics)]
while any(p.get_subscription_count() < 1 for p in pubs):
    time.sleep(0.01)
# The recorder's side of each match: message 0 of every topic, acknowledged by the recorder's
# reader (a reader acknowledges only a writer it has matched), before the paced run starts.
sent = [1] * topics
msg = String()
for i, p in enumerate(pubs):
    msg.data = f'{i} 0'
    p.publish(msg)
for p in pubs:
    if not p.wait_for_all_acked(Duration(seconds=60)):
        sys.exit('load_publisher: the recorder did not acknowledge message 0 in 60 s')
print('publishing', flush=True)
start = time.monotonic()
k = 0
while True:
    elapsed = time.monotonic() - start
    if elapsed >= duration:
        break
    if k >= elapsed * rate:
        time.sleep(0.0005)
        continue
    i = k % topics
    msg.data = f'{i} {sent[i]}'
    pubs[i].publish(msg)
    sent[i] += 1
    k += 1
took = time.monotonic() - start
print('sent ' + ' '.join(map(str, sent)) + f' in {took:.3f} s', flush=True)
rclpy.spin(node)   # stay until ended: a reliable writer delivers its last messages
"""


def run_recording(spawn, tmp_path: Path, duration_s: float, rate_hz: float = 5000.0,
                  topics: int = 5) -> dict:
    """Record the load publisher with mcap_record; return sent and recorded counts."""
    out = tmp_path / 'load'
    rec = spawn([executable('mcap_record'), '-o', out,
                 *[f'/load/t{i}' for i in range(topics)]], name='mcap_record')
    pub = spawn([sys.executable, '-c', LOAD, str(duration_s), str(rate_hz), str(topics)],
                name='load_publisher')
    assert wait_for(lambda: 'sent ' in spawn.output(pub), duration_s + 120), \
        spawn.output(pub) + spawn.output(rec)
    m = re.search(r'sent ([\d ]+) in ([\d.]+) s', spawn.output(pub))
    sent = [int(v) for v in m.group(1).split()]
    took = float(m.group(2))
    total = sum(sent)
    # Wait until the recorder reports every message (it prints counts once a second), then
    # end it as a user would.
    def recorded() -> int:
        found = re.findall(r'/load/t\d+ (\d+) msgs', spawn.output(rec))
        return sum(int(v) for v in found[-topics:]) if len(found) >= topics else 0
    wait_for(lambda: recorded() >= total, 60)
    assert spawn.stop(rec, signal.SIGINT, timeout=60) == 0, spawn.output(rec)[-2000:]
    spawn.stop(pub)
    with warnings.catch_warnings():
        warnings.simplefilter('error', BagWarning)
        s = summary(out)
        seqs: list[list[int]] = [[] for _ in range(topics)]
        for _, msg, _ in read_messages(out):
            i, seq = map(int, msg.data.split())
            seqs[i].append(seq)
    gaps = [sorted(set(range(n)) - set(got)) for n, got in zip(sent, seqs)]
    missing = sum(len(g) for g in gaps)
    duplicated = sum(len(got) - len(set(got)) for got in seqs)
    in_order = all(got == sorted(got) for got in seqs)
    return {'sent': total, 'rate_hz': total / took, 'recorded': s.message_count,
            'missing': missing, 'duplicated': duplicated, 'in_order': in_order,
            'complete': s.complete, 'bytes': s.size_bytes, 'per_topic': sent,
            'missing_first': [(i, g[:5], n) for i, (g, n) in enumerate(zip(gaps, sent)) if g]}


def _check_recording(spawn, tmp_path, duration_s: float) -> None:
    r = run_recording(spawn, tmp_path, duration_s)
    assert r['complete']
    assert r['missing'] == 0 and r['duplicated'] == 0 and r['in_order'], r
    assert r['recorded'] == r['sent'], r
    assert r['rate_hz'] > 4000, r   # the load was really applied (pacing is not a promise)
    record('load', f'mcap_record of 5 topics at 5,000 msg/s in total, {duration_s:g} s',
           f'{r["sent"]} messages sent at {r["rate_hz"]:.0f} msg/s',
           f'{r["missing"]} missing, {r["duplicated"]} duplicated (every sequence number '
           f'checked against the publisher)', **{k: v for k, v in r.items() if k != 'per_topic'})


def test_recording_5000_messages_per_second_loses_nothing(spawn, tmp_path):
    _check_recording(spawn, tmp_path, 3.0)


@pytest.mark.soak
@pytest.mark.timeout(900)
def test_soak_recording_5000_messages_per_second_for_60_s(spawn, tmp_path):
    _check_recording(spawn, tmp_path, max(60.0 * SCALE, 3.0))


# Publishes `frames` frames world -> f<i> per step (one TFMessage of them all, as
# robot_state_publisher does), stamps advancing 1/rate s per step from
# the wall-clock time of start-up, `speed` times faster than real time, for `sim` seconds.
FRAMES = r"""
import math, sys, time, rclpy
from geometry_msgs.msg import TransformStamped
from tf2_msgs.msg import TFMessage
from kin_ros.ros.qos import TF_TOPIC, tf_qos
sim_s, frames, rate, speed = (float(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3]),
                              float(sys.argv[4]))
rclpy.init()
node = rclpy.create_node('frames_publisher')
pub = node.create_publisher(TFMessage, TF_TOPIC, tf_qos())
while pub.get_subscription_count() < 1:
    time.sleep(0.01)
msgs = []
for i in range(frames):
    m = TransformStamped()
    m.header.frame_id, m.child_frame_id = 'world', f'f{i}'
    m.transform.rotation.w = 1.0
    m.transform.translation.y = float(i)
    msgs.append(m)
t0 = time.time_ns()
steps = int(sim_s * rate)
start = time.monotonic()
print('publishing', flush=True)
for k in range(steps):
    while (time.monotonic() - start) * speed * rate < k:
        time.sleep(0.0005)
    stamp = t0 + k * round(1e9 / rate)
    sec, nsec = divmod(stamp, 10**9)
    for m in msgs:
        m.header.stamp.sec, m.header.stamp.nanosec = sec, nsec
        m.transform.translation.x = k / rate
    pub.publish(TFMessage(transforms=msgs))
    if k % int(rate) == 0:
        print(f'step {k}', flush=True)
print(f'done {steps * frames} in {time.monotonic() - start:.1f} s', flush=True)
rclpy.spin(node)
"""


def _rss_kib(pid: int) -> tuple[int, int]:
    status = Path(f'/proc/{pid}/status').read_text()
    rss = int(re.search(r'VmRSS:\s+(\d+)', status).group(1))
    hwm = int(re.search(r'VmHWM:\s+(\d+)', status).group(1))
    return rss, hwm


def run_frames(spawn, sim_s: float, speed: float = 5.0) -> dict:
    """Drive ``tf_echo f0 f99`` with 100 frames at 100 Hz; sample its memory every second."""
    echo = spawn([executable('tf_echo'), 'f0', 'f99', '--rate', '10'])
    pub = spawn([sys.executable, '-c', FRAMES, str(sim_s), '100', '100', str(speed)],
                name='frames_publisher')
    assert wait_for(lambda: 'publishing' in spawn.output(pub), 60), spawn.output(pub)
    samples = []
    deadline = time.monotonic() + sim_s / speed * 3 + 120
    while 'done ' not in spawn.output(pub) and time.monotonic() < deadline:
        assert echo.poll() is None, spawn.output(echo)[-2000:]
        samples.append(_rss_kib(echo.pid)[0])
        time.sleep(1.0)    # the sampling period of the memory curve, not a wait
    assert 'done ' in spawn.output(pub), spawn.output(pub)[-2000:]
    rss, hwm = _rss_kib(echo.pid)
    out = spawn.output(echo)
    first = out.find('At time')
    errors = out[first:].count('Waiting for transform') if first >= 0 else -1
    return {'samples_kib': samples, 'peak_rss_mib': hwm / 1024, 'final_rss_mib': rss / 1024,
            'lookup_errors_after_first': errors, 'printed': out.count('At time'),
            'published': int(re.search(r'done (\d+)', spawn.output(pub)).group(1))}


def test_a_tf_flood_does_not_starve_the_listening_nodes_timer(spawn):
    # 100 frames at 100 Hz at 10x: 100,000 transforms/s, more than one loaded core inserts.
    # The listener drains its queue in bursts; a burst bounded only by a message count (1000
    # messages of 100 transforms) held the executor for seconds, and tf_echo's 10 Hz timer
    # printed 2 lines in 12 s. Bounded in time, the timer runs between bursts.
    r = run_frames(spawn, 30.0, speed=10.0)
    took_s = 30.0 / 10.0
    assert r['lookup_errors_after_first'] == 0, r
    assert r['printed'] >= 10 * took_s / 3, r


@pytest.mark.soak
@pytest.mark.timeout(900)
def test_soak_100_frames_at_100_hz_for_10_minutes_of_stamped_time(spawn):
    sim_s = max(600.0 * SCALE, 30.0)
    r = run_frames(spawn, sim_s)
    assert r['lookup_errors_after_first'] == 0 and r['printed'] > 5, r
    s = r['samples_kib']
    # Bounded by the cache window: the memory of the last fifth is within 20 MiB of the memory
    # half way through, when the 10 s window had long been full (at 5x, 2 s of real time; a
    # publisher slowed down by load takes longer to fill it, so not a fixed early sample).
    # Keeping every transform would add 100 MiB over the second half.
    assert max(s[-max(1, len(s) // 5):]) <= s[len(s) // 2] + 20 * 1024, s
    record('load', f'100 frames at 100 Hz into tf_echo, {sim_s:g} s of stamped time at 5x',
           f'{r["published"]} transforms', f'0 lookup errors at time 0; peak RSS '
           f'{r["peak_rss_mib"]:.0f} MiB, final {r["final_rss_mib"]:.0f} MiB',
           **{k: v for k, v in r.items() if k != 'samples_kib'})
