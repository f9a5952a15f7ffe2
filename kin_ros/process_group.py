"""Child processes in sessions of their own: end one and its group, or lower its CPU share."""

import os
import signal
import subprocess


def stop_process_group(proc: subprocess.Popen, sig: int = signal.SIGINT,
                       timeout: float = 10.0, *, signalled: bool = False) -> int:
    """Send ``sig`` to ``proc``'s process group, wait up to ``timeout`` s, then SIGKILL it.

    The child must have been started with ``start_new_session=True`` (its pid is its group
    id). The final SIGKILL also ends whatever the child left behind in its group. Returns the
    child's exit code (negative: the signal that ended it). ``signalled``: the group has had
    ``sig`` already; only wait (a second signal can reach a child that is finalizing, when
    Python has given the signal its default action back, and kill it).
    """
    if proc.poll() is None:
        if not signalled:
            try:
                os.killpg(proc.pid, sig)
            except ProcessLookupError:
                pass
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            pass
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
    return proc.wait()


def stop_process_groups(procs: list[subprocess.Popen], sig: int = signal.SIGINT,
                        timeout: float = 20.0) -> list[int]:
    """End several children as ``stop_process_group`` does, signalling them all first.

    Each child gets ``sig`` at once, then up to ``timeout`` s (each) to end before SIGKILL.
    Returns their exit codes, in order.
    """
    for proc in procs:
        if proc.poll() is None:
            try:
                os.killpg(proc.pid, sig)
            except ProcessLookupError:
                pass
    return [stop_process_group(proc, sig, timeout, signalled=True) for proc in procs]


def lower_session_priority(nice: int) -> None:
    """Run the calling process at ``nice`` (0..19) or nicer, also against other sessions.

    With autogroup scheduling (``/proc/sys/kernel/sched_autogroup_enabled``, on by default in
    most distributions) each session shares the CPU as one group whatever its processes' nice
    values: a process alone in its session at nice 10 still takes a full share from the others.
    Writing ``/proc/self/autogroup`` gives the session the same nice. A process that shares its
    session with others lowers them all.
    """
    os.nice(max(0, nice - os.nice(0)))
    try:
        with open('/proc/self/autogroup', 'w') as group:
            group.write(str(nice))
    except OSError:
        pass   # no autogroup scheduling here: the process's nice is all there is


def process_alive(pid: int) -> bool:
    """Whether process ``pid`` runs (a zombie does not)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:   # a zombie child of this process counts as ended
        with open(f'/proc/{pid}/stat') as f:
            return f.read().rsplit(')', 1)[-1].split()[0] != 'Z'
    except OSError:
        return False
