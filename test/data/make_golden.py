"""Regenerate the golden recording ``test/data/golden_drive`` with our own tools.

``drive_publisher.py`` publishes 40 messages per topic at 20 Hz with fixed header stamps
(1700000000 s + i / 20) while ``mcap_record`` records ``/odom``, ``/kin/tf`` and
``/kin/tf_static`` (``--legacy-topics``: the golden recording is one made before kin_ros moved
to ``/tf``, so that old recordings stay tested); the publisher waits until the recorder's
subscriptions have matched, so nothing is lost. Run from the repository root with the
environment the Makefile sets::

    ROS_DOMAIN_ID=215 .venv/bin/python test/data/make_golden.py [OUT]
"""

import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import tempfile
import time

HERE = Path(__file__).resolve().parent
GOLDEN = HERE / 'golden_drive'
TOPICS = ('/odom', '/kin/tf', '/kin/tf_static')
COUNT = 40
RATE = 20.0
STAMP_BASE = 1_700_000_000 * 10**9


def make(out: Path, bin_dir: Path | None = None, timeout: float = 60.0) -> Path:
    """Record the golden drive to ``out`` (a new bag directory); return ``out``."""
    bin_dir = bin_dir or Path(sys.executable).parent
    env = dict(os.environ)
    env.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    env.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / out.name
        rec = subprocess.Popen([str(bin_dir / 'mcap_record'), '-o', str(bag), *TOPICS],
                               env=env, start_new_session=True, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)
        try:
            pub = subprocess.run(
                [sys.executable, str(HERE / 'drive_publisher.py'), '--rate', str(RATE),
                 '--count', str(COUNT), '--stamp-base', str(STAMP_BASE),
                 '--wait-subscribers', '1', '--legacy-topics'], env=env, timeout=timeout,
                capture_output=True, text=True)
            if pub.returncode != 0:
                raise RuntimeError(f'drive_publisher failed: {pub.stdout}{pub.stderr}')
            time.sleep(1.0)  # the recorder's last flush
        finally:
            os.killpg(rec.pid, signal.SIGINT)
            rec.wait(timeout=20)
        if out.exists():
            shutil.rmtree(out)
        shutil.copytree(bag, out)
    return out


if __name__ == '__main__':
    target = Path(sys.argv[1]) if len(sys.argv) > 1 else GOLDEN
    print(f'wrote {make(target)}')
