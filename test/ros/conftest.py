"""ROS tests: processes over loopback DDS, each session in its own ROS_DOMAIN_ID.

``probe`` is an rclpy node in the test process, spun in a background thread, with helpers to
collect messages from a topic and to wait for a condition.
"""

import inspect
import os
import signal
import sys
import threading
import time
import traceback

import numpy as np
import pytest

if 'rclpy' in sys.modules and sys.modules['rclpy'] is None:
    raise pytest.UsageError('test/ros needs rclpy: run it in its own pytest session '
                            '(make test runs test/core and test/ros separately)')

import rclpy  # noqa: E402
from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402

from kin_ros.ros.rclpy_internals import stop_executor_threads  # noqa: E402

from procs import executable, stop_process  # noqa: E402, F401 - for the tests here
import seen  # noqa: E402


def wait_for(predicate, timeout: float = 10.0, period: float = 0.02) -> bool:
    """Poll ``predicate`` until it is true or ``timeout`` seconds pass; return its last value.

    Giving up, it prints where it waited, the predicate's last value and what the test saw
    (``seen.report()``: the probe's topics, the commands sent, the processes' logs); pytest
    shows it with the failure.
    """
    started = time.monotonic()
    deadline = started + timeout
    while True:
        value = predicate()
        if value or time.monotonic() > deadline:
            if not value:
                _report_give_up(value, time.monotonic() - started)
            return value
        time.sleep(period)


def _report_give_up(value, waited: float) -> None:
    caller = inspect.stack(context=1)[2]
    line = (caller.code_context or [''])[0].strip()
    text = repr(value)
    print(f'\n=== wait_for gave up after {waited:.1f} s at {caller.filename.rsplit("/", 1)[-1]}:'
          f'{caller.lineno}: {line}\n    last value: '
          f'{text if len(text) < 300 else text[:297] + "..."}\n{seen.report()}', flush=True)


def call_service(client, request, timeout: float = 30.0, resend: float = 2.0):
    """Call ``client``'s service (spun elsewhere) and return the response.

    Asked again every ``resend`` s without an answer: a server that has not yet matched a new
    client's response reader drops its answer (Fast DDS logs "failed to send response
    (timeout)"). Only for idempotent requests: a get, a set of the same value, a pause.
    """
    deadline = time.monotonic() + timeout
    while True:
        future = client.call_async(request)
        if wait_for(future.done, min(resend, max(0.0, deadline - time.monotonic()))):
            return future.result()
        client.remove_pending_request(future)
        if time.monotonic() >= deadline:
            raise AssertionError(f'{client.srv_name} did not answer within {timeout:g} s '
                                 f'(server ready: {client.service_is_ready()})\n'
                                 + seen.report())


def assert_receive_rate_follows_stamps(path, info, topic: str) -> None:
    """Assert ``info``'s rate of ``topic`` and that its receive times follow its stamps.

    ``info`` is ``summary(path)`` (``bag info``) of the recording at ``path``.

    The rate is the receive-time rate of the file's records: count over the span of the log
    times (``kin_ros.units.rate_hz``, tf2's rule), so one stall at either end of a short
    recording moves it (a first message received 318 ms late gave 57 Hz for 2.5 s of a 50 Hz
    publisher). The stamps are compared through the median period instead.
    """
    from kin_ros.bag.reader import iter_records
    from kin_ros.ros.conversions import time_msg_to_ns
    from kin_ros.units import rate_hz

    records = [(time_msg_to_ns(m.header.stamp), log_time)
               for _, m, log_time, _, _, _ in iter_records(path, [topic])]
    stamps, received = (np.array(v, dtype=np.int64) for v in zip(*records))
    # bag info's rule (tested on its own in test_bag_files) on what the records say.
    expected = rate_hz(len(received), int(received[-1] - received[0]))
    assert info.topics[topic].rate_hz == pytest.approx(expected, rel=1e-9)
    assert np.median(np.diff(received)) == pytest.approx(np.median(np.diff(stamps)), rel=0.1)


class Probe:
    """A test-side node: subscribe to topics and collect what arrives."""

    def __init__(self, name: str, *, single_threaded: bool = False, start: bool = True):
        """Create the node in a context of its own; ``start=False`` leaves ``thread`` unstarted.

        ``single_threaded`` spins it with a SingleThreadedExecutor (``rclpy.spin``'s case)
        instead of a two-thread MultiThreadedExecutor.
        """
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = (SingleThreadedExecutor(context=self.context) if single_threaded
                         else MultiThreadedExecutor(num_threads=2, context=self.context))
        self.executor.add_node(self.node)
        self.died: str | None = None
        self._closing = threading.Event()
        seen.watch(f'probe {name}', self.report)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        if start:
            self.thread.start()

    def _spin(self):
        try:
            while self.context.ok() and not self._closing.is_set():
                self.executor.spin_once(timeout_sec=0.1)
        except Exception:  # noqa: BLE001 - kept for the report; normal while shutting down
            if self.context.ok():
                self.died = traceback.format_exc()
                print(f'probe {self.node.get_name()}: its executor died:\n{self.died}',
                      flush=True)

    def report(self) -> str:
        """Say whether the probe still spins (a dead probe stops every collected topic)."""
        if self.died:
            return f'its executor DIED:\n{self.died}'
        return 'spinning' if self.thread.is_alive() else 'not spinning'

    def collect(self, msg_type, topic: str, *, depth: int = 1000, latched: bool = False,
                reliable: bool = True) -> list:
        """Subscribe ``topic``; the returned list fills with messages as they arrive."""
        qos = QoSProfile(
            depth=depth,
            reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
            durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                        else DurabilityPolicy.VOLATILE))
        received: list = []
        arrivals = seen.Arrivals(topic, received)

        def on_message(msg) -> None:
            received.append(msg)
            arrivals.note()

        self.node.create_subscription(msg_type, topic, on_message, qos)
        seen.watch(f'probe {self.node.get_name()} collecting {topic}', arrivals.report)
        return received

    def collect_transforms(self, topic: str = '/tf', *, latched: bool = False) -> list:
        """Subscribe ``topic`` (``tf2_msgs/TFMessage``); the list fills with its transforms.

        Each message's ``TransformStamped`` items are appended in order, as tf2_ros's listener
        takes them; ``latched`` reads ``/tf_static`` (transient local) as a late joiner does.
        """
        from tf2_msgs.msg import TFMessage
        # Keep-last 1000 like collect(): tf2's 100 (2 s at 50 Hz) overflows when this process
        # lags on a loaded machine, and a transform a test waits for is dropped unseen.
        qos = QoSProfile(
            depth=1000, reliability=ReliabilityPolicy.RELIABLE,
            durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                        else DurabilityPolicy.VOLATILE))
        received: list = []
        arrivals = seen.Arrivals(topic, received)

        def on_message(msg) -> None:
            received.extend(msg.transforms)
            arrivals.note(len(msg.transforms))

        self.node.create_subscription(TFMessage, topic, on_message, qos)
        seen.watch(f'probe {self.node.get_name()} collecting {topic}', arrivals.report)
        return received

    def close(self):
        """End the spin loop, let running callbacks finish, then destroy (as runtime does).

        (``Executor.shutdown`` destroys its guard condition at once; a callback still queued
        in the thread pool then ran on a destroyed node, and its task printed "The following
        exception was never retrieved" at exit.)
        """
        self._closing.set()
        if self.thread.ident is not None:
            self.thread.join(timeout=5.0)
        stop_executor_threads(self.executor)
        self.executor.shutdown(timeout_sec=2.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture
def probe(request):
    """Give the test an rclpy node in its process, spinning in a thread for its duration.

    A module that sets ``PROBE_SINGLE_THREADED = True`` gets a SingleThreadedExecutor: the
    simulator tests, whose ``Commander`` thread must publish every 50 ms. Under the two-thread
    executor every faulthandler sample of a failing run found its spinning thread in rclpy's
    scan of its futures, holding the GIL, while the commands paused for seconds.
    """
    name = ''.join(c if c.isalnum() else '_' for c in request.node.name)[:40]
    single = getattr(request.module, 'PROBE_SINGLE_THREADED', False)
    p = Probe('probe_' + name, single_threaded=single)
    yield p
    p.close()


def processes_in_this_domain() -> dict[int, str]:
    """Return ``{pid: command line}`` of the other live processes in this session's ROS domain.

    Every process a test starts inherits ``ROS_DOMAIN_ID`` (claimed by this session alone); the
    kin_ros graph daemon, which lives for the session by design, is left out.
    """
    marker = f'ROS_DOMAIN_ID={os.environ["ROS_DOMAIN_ID"]}'.encode()
    found = {}
    for entry in os.listdir('/proc'):
        if not entry.isdigit() or int(entry) == os.getpid():
            continue
        try:
            with open(f'/proc/{entry}/environ', 'rb') as f:
                if marker not in f.read().split(b'\0'):
                    continue
            with open(f'/proc/{entry}/cmdline', 'rb') as f:
                command = f.read().replace(b'\0', b' ').decode(errors='replace').strip()
        except OSError:   # ended meanwhile, or not ours to read
            continue
        if command and 'kin_ros.commands.daemon_server' not in command:
            found[int(entry)] = command
    return found


@pytest.fixture(scope='module', autouse=True)
def _no_process_outlives_its_module():
    """Fail a test module that leaves a process of its own running (it would poison the next).

    Checked once the module's fixtures, module-scoped ones too (a browser, a launch peer),
    have ended their processes; a straggler gets 5 s to end by itself, then it is killed and
    the module's last test errors naming it.
    """
    yield
    deadline = time.monotonic() + 5.0
    left = processes_in_this_domain()
    while left and time.monotonic() < deadline:
        time.sleep(0.1)
        left = processes_in_this_domain()
    for pid in left:
        try:
            os.kill(pid, signal.SIGKILL)
        except OSError:
            pass
    assert not left, f'processes left running by this module (killed now): {left}'
