"""Run a test selection N times in a row, some runs with every core kept busy (make test-repeat).

Each run is a fresh pytest session (its own ``ROS_DOMAIN_ID``, claimed by ``test/conftest.py``)
whose output goes to ``<log-dir>/run_NN.log``. ``--load K`` runs K of the N runs, spread evenly
(every N/K-th, the last one included), beside ``cpu_burn.py``, which this script starts in a
process group of its own and always ends, also on Ctrl-C, SIGTERM or a failing run. One line
per run says pass or fail and lists the failed tests; the last line sums up.
"""

import argparse
import os
from pathlib import Path
import re
import signal
import subprocess
import sys
import time

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent
sys.path.insert(0, str(REPO))

from kin_ros.process_group import stop_process_group  # noqa: E402

SUMMARY = re.compile(r'^=*\s*(\d+ (?:passed|failed|error|errors|skipped|deselected)\b.*?)'
                     r' in [0-9.]+s\b')
FAILED = re.compile(r'^(FAILED|ERROR) ')


def loaded_runs(runs: int, load: int) -> set[int]:
    """Return the 1-based run numbers that run under load: every runs/load-th one."""
    load = max(0, min(load, runs))
    return {(j + 1) * runs // load for j in range(load)} if load else set()


def _terminate(signum, frame):
    raise KeyboardInterrupt(f'signal {signum}')


def _outcome(log: Path) -> tuple[str, list[str]]:
    """Return pytest's summary line and its FAILED/ERROR lines from a run's log."""
    lines = log.read_text(errors='replace').splitlines()
    summary = next((m.group(1).strip() for line in reversed(lines) if (m := SUMMARY.match(line))),
                   'no pytest summary')
    return summary, [line for line in lines if FAILED.match(line)]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--runs', type=int, default=10, help='how many runs (default 10)')
    parser.add_argument('--load', type=int, default=2,
                        help='how many of them run beside cpu_burn.py (default 2)')
    parser.add_argument('--workers', type=int, default=None,
                        help='cpu_burn.py workers (default: one per core)')
    parser.add_argument('--log-dir', type=Path, default=None,
                        help='default: build/test-repeat/<UTC time>')
    parser.add_argument('tests', nargs='*', default=['test/ros'],
                        help='pytest arguments (default: test/ros)')
    args = parser.parse_args(argv)
    if args.runs < 1:
        parser.error('--runs must be at least 1')
    log_dir = args.log_dir or REPO / 'build' / 'test-repeat' / time.strftime(
        '%Y%m%dT%H%M%SZ', time.gmtime())
    log_dir.mkdir(parents=True, exist_ok=True)
    loaded = loaded_runs(args.runs, args.load)
    # Started in the background (nohup, `&`) it inherits SIGINT ignored; its runs must not.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, _terminate)
    signal.signal(signal.SIGHUP, _terminate)
    print(f'test-repeat: {args.runs} runs of pytest {" ".join(args.tests)}, '
          f'under load: {sorted(loaded) or "none"}; logs in {log_dir}', flush=True)
    results: list[tuple[int, bool, bool, float]] = []
    started = time.monotonic()
    try:
        for i in range(1, args.runs + 1):
            under_load = i in loaded
            log = log_dir / f'run_{i:02d}.log'
            burner = test = None
            t0 = time.monotonic()
            try:
                if under_load:
                    burn = [sys.executable, str(HERE / 'cpu_burn.py'), '--watch-pid',
                            str(os.getpid())]
                    if args.workers:
                        burn += ['--workers', str(args.workers)]
                    burner = subprocess.Popen(burn, stdout=subprocess.DEVNULL,
                                              stdin=subprocess.DEVNULL, start_new_session=True)
                with open(log, 'wb') as out:
                    test = subprocess.Popen(
                        [sys.executable, '-m', 'pytest', '-q', '-p', 'no:cacheprovider',
                         *args.tests], cwd=REPO, stdout=out, stderr=subprocess.STDOUT,
                        stdin=subprocess.DEVNULL, start_new_session=True)
                    rc = test.wait()
            finally:
                if test is not None:
                    stop_process_group(test, signal.SIGINT, timeout=20)
                if burner is not None:
                    stop_process_group(burner, signal.SIGTERM, timeout=5)
            seconds = time.monotonic() - t0
            summary, failures = _outcome(log)
            ok = rc == 0
            results.append((i, under_load, ok, seconds))
            print(f'test-repeat: run {i}/{args.runs} {"under load" if under_load else "quiet"}: '
                  f'{"PASS" if ok else "FAIL"} ({summary}; {seconds:.0f} s) {log}', flush=True)
            for line in failures:
                print(f'    {line}', flush=True)
    except KeyboardInterrupt:
        print(f'test-repeat: interrupted during run {len(results) + 1}', flush=True)
    passed = sum(ok for _, _, ok, _ in results)
    load_runs = [ok for _, lo, ok, _ in results if lo]
    streak = best = 0
    for _, _, ok, _ in results:
        streak = streak + 1 if ok else 0
        best = max(best, streak)
    print(f'test-repeat: {passed}/{len(results)} runs passed ({sum(load_runs)}/{len(load_runs)} '
          f'under load), longest streak {best} in a row, '
          f'{time.monotonic() - started:.0f} s in all', flush=True)
    return 0 if results and passed == len(results) == args.runs else 1


if __name__ == '__main__':
    raise SystemExit(main())
