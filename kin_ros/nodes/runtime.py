"""How every kin_ros executable starts, spins and stops (the Jazzy pattern, in one place).

Each executable's ``main`` is ``def main(args: Sequence[str] | None = None) -> int`` (``args``:
the command line without the program name; None reads ``sys.argv``) and returns
``run(NAME, args, start, parse=...)``, which:

1. splits the command line into the program's own arguments and the ``--ros-args ... [--]``
   blocks; rclpy gets only the blocks, so a program's own ``FROM:=TO`` is never read as a
   deprecated ROS 1 remap rule, and a stray ``name:=value`` is an error instead of ignored;
2. parses the own arguments with ``parse`` (an ``ArgumentParser`` prints one line on an error;
   a program without ``parse`` takes none);
3. initialises rclpy with SIGINT and SIGTERM raising ``KeyboardInterrupt`` (rclpy's own
   handler shuts the context down under a running multithreaded executor, which then fails
   while it builds its next wait set, and main-thread publishers fail with "context is
   invalid"). While ``start`` builds the nodes, while the executor spins in the main thread,
   while ``Spin.foreground`` works and while ``Spin.on_exit`` runs, the signal is only noted:
   starting completes, spinning ends after the step that is running, the foreground at its
   next look at its ``stop``, and ``on_exit`` always runs. A callback is never cut
   in the middle (an exception raised inside a writer's half-done chunk would leave the
   recording with a chunk that its own index contradicts);
4. builds the nodes with ``start(options)``: a ``Node``, a list of them, or a ``Spin`` that
   also says how to spin them;
5. spins until Ctrl-C, SIGTERM, an external shutdown, ``Spin.until()``, or the end of
   ``Spin.foreground`` (work in the main thread while a thread spins);
6. runs ``Spin.on_exit``, destroys every node, and shuts rclpy down (``try_shutdown``).

Ctrl-C twice (or SIGINT from the process group and again from ``ros2 launch``, at any spacing)
ends the program as once does: from the first interrupt that is acted on (raised, or taken by a
spin loop) and from the end of spinning on, further SIGINTs and SIGTERMs are only noted, so
stopping the executor, ``on_exit``, destroying the nodes and the shutdown always complete.
``init_ros`` makes interrupts raise again. When the process ends with ``run`` (``exiting``),
SIGINT and SIGTERM are ignored from the destroying of the nodes on: Python gives every signal
with a Python handler its default action back while it finalizes, and a second Ctrl-C then
killed the process (status -2). That teardown is bounded: if destroying the nodes, the
shutdown and the interpreter's exit have not ended the process within ``TEARDOWN_LIMIT_S``
(a thread stuck below Python, where no signal reaches it), the stacks of its threads go to
stderr (``faulthandler``: ``Timeout (0:00:08)!``) and it exits with status 1, before
``ros2 launch``'s SIGKILL (15 s after its SIGINT) would end it without a word.

Exit status: 0 on success and after Ctrl-C or SIGTERM; 2 with one line ``NAME: reason`` (no
traceback) for a bad argument or parameter while starting (``UsageError``, ``ValueError``,
``ParameterException``, malformed ``--ros-args``); 1 with one line
for the failures a program lists in ``failures`` (a port taken, a file that cannot be read);
otherwise what ``Spin.foreground`` or ``Spin.on_exit`` returns.
"""

from __future__ import annotations

from dataclasses import dataclass
import faulthandler
import os
import signal
import sys
import tempfile
import threading
from typing import Any, Callable, Sequence

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import (
    Executor,
    ExternalShutdownException,
    MultiThreadedExecutor,
    SingleThreadedExecutor,
)
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from kin_ros.arguments import (
    EXIT_FAILURE,
    EXIT_OK,
    EXIT_USAGE,
    ArgumentParser,
    UsageError,
    split_ros_args,
)
from kin_ros.nodes.interrupts import (
    InterruptibleStop,
    deferred_here,
    handle_signal,
    interrupt_pending,
    interrupts_deferred,
    mark_stopping,
    take_interrupt,
)
from kin_ros.nodes.interrupts import reset as reset_interrupts
from kin_ros.ros.rclpy_internals import RCLError, UnknownROSArgsError, stop_executor_threads

__all__ = ['EXIT_OK', 'EXIT_FAILURE', 'EXIT_USAGE', 'ArgumentParser', 'Ending',
           'InterruptibleStop', 'Spin', 'UsageError', 'init_ros', 'interrupt_pending',
           'interrupts_deferred', 'run', 'run_node', 'spin_nodes', 'split_ros_args']

#: Seconds between two wake-ups of a spin loop: Python runs signal handlers only between
#: bytecodes, and a node without timers would otherwise sleep in the wait set through Ctrl-C.
WAKE_S = 0.1
#: Longest teardown (s) of a program that ends with ``run``: destroying the nodes, the
#: shutdown, the interpreter's exit (see the module text).
TEARDOWN_LIMIT_S = 8.0


@dataclass(frozen=True)
class Ending:
    """How spinning ended, as ``Spin.on_exit`` receives it."""

    #: Ctrl-C, SIGTERM or a shutdown of the context from outside.
    interrupted: bool
    #: One of ``Spin.catch`` raised while spinning (spinning stopped), else None.
    error: BaseException | None = None


@dataclass
class Spin:
    """What ``run`` spins and how; every field but ``nodes`` is optional."""

    nodes: Sequence[Node]
    #: Executor threads; 1 spins a ``SingleThreadedExecutor``.
    threads: int = 2
    #: Spinning stops (normally) as soon as this returns True; checked after every step.
    until: Callable[[], bool] | None = None
    #: Called in the spinning thread after every executor step (at least every ``wake`` s).
    after_step: Callable[[], object] | None = None
    #: Work for the main thread while another thread spins: ``foreground(stop)`` returns the
    #: exit status (None: 0) and its end ends the program. Ctrl-C and SIGTERM never raise in
    #: it: they set ``stop`` (an ``InterruptibleStop``), as does the end of spinning (the
    #: context shut down), and the work ends at its next look at ``stop``.
    foreground: Callable[[threading.Event], int | None] | None = None
    #: Called once after spinning, before the nodes are destroyed (also after Ctrl-C); returns
    #: the exit status (None: keep the status so far).
    on_exit: Callable[[Ending], int | None] | None = None
    #: Exceptions that stop spinning and go to ``on_exit`` as ``Ending.error``.
    catch: tuple[type[BaseException], ...] = ()
    #: Longest wait of one executor step (s).
    wake: float = WAKE_S


def init_ros(args: Sequence[str] | None = None) -> None:
    """Initialise rclpy (``args``: a full argv) with SIGINT and SIGTERM raising Ctrl-C.

    ``KeyboardInterrupt`` ends the spin loops here; the executor is stopped first (waiting for
    running callbacks), then the nodes, then the context.
    """
    rclpy.init(args=None if args is None else list(args),
               signal_handler_options=SignalHandlerOptions.NO)
    reset_interrupts()
    signal.signal(signal.SIGINT, handle_signal)
    signal.signal(signal.SIGTERM, handle_signal)


def _init_quietly(argv: list[str]) -> None:
    """``init_ros(argv)``; when rcl refuses the arguments, drop the lines it logged itself.

    rcl logs "Failed to parse global arguments" to the process's stderr before rclpy raises;
    the caller prints the reason in one line instead. On success what rcl wrote is kept.
    """
    sys.stderr.flush()
    with tempfile.TemporaryFile() as captured:
        saved = os.dup(2)
        os.dup2(captured.fileno(), 2)
        failed = True
        try:
            init_ros(argv)
            failed = False
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            if not failed:
                captured.seek(0)
                text = captured.read()
                if text:
                    os.write(2, text)


def _new_executor(threads: int) -> Executor:
    if threads <= 1:
        return SingleThreadedExecutor()
    return MultiThreadedExecutor(num_threads=threads)


def _stop(executor: Executor) -> None:
    stop_executor_threads(executor)
    executor.shutdown(timeout_sec=5.0)


def _spin_loop(executor: Executor, until: Callable[[], bool] | None,
               after_step: Callable[[], object] | None, wake: float,
               stop: threading.Event | None = None) -> None:
    ok = executor.context.ok
    while ok() and not (stop is not None and stop.is_set()):
        executor.spin_once(timeout_sec=wake)
        if after_step is not None:
            after_step()
        if take_interrupt():
            raise KeyboardInterrupt
        if until is not None and until():
            return


def spin_nodes(nodes: Sequence[Node], threads: int = 2, *,
               until: Callable[[], bool] | None = None,
               after_step: Callable[[], object] | None = None, wake: float = WAKE_S) -> bool:
    """Spin ``nodes`` in one executor until Ctrl-C, SIGTERM, shutdown or ``until()``.

    Returns True when interrupted (Ctrl-C, SIGTERM, the context shut down from outside), False
    when ``until()`` became true. The executor is shut down on return, after its running
    callbacks have finished.
    """
    # From the executor's construction (a KeyboardInterrupt inside MultiThreadedExecutor's
    # __init__ left a half-built one, whose __del__ raised) to its shutdown, Ctrl-C is only
    # noted; callbacks in this thread are never cut, the loop ends between steps.
    with deferred_here():
        executor = _new_executor(threads)
        for node in nodes:
            executor.add_node(node)
        try:
            _spin_loop(executor, until, after_step, wake)
            return not executor.context.ok()
        except (KeyboardInterrupt, ExternalShutdownException):
            return True
        finally:
            _stop(executor)


def _spin_beside(spin: Spin) -> int | None:
    """Spin in a thread while ``spin.foreground`` runs in this one; return its status.

    Ctrl-C never cuts the foreground's work (a publish and its count, a recording's chunk):
    it sets ``stop``, and the spinner takes it (``KeyboardInterrupt``, raised here after the
    foreground's end). From the executor's construction to its shutdown interrupts are only
    noted, so the executor is always stopped (a thread left waiting in rcl aborts the
    interpreter's exit).
    """
    errors: list[BaseException] = []
    with deferred_here():
        executor = _new_executor(spin.threads)
        for node in spin.nodes:
            executor.add_node(node)
        stop = InterruptibleStop()
        # Executor.wake() only rebuilds the wait set; a node's guard condition ends the
        # spinner's wait of up to ``spin.wake`` s at once when the foreground is done.
        waker = spin.nodes[0].create_guard_condition(lambda: None) if spin.nodes else None

        def loop() -> None:
            try:
                _spin_loop(executor, spin.until, spin.after_step, spin.wake, stop)
            except ExternalShutdownException:
                pass
            except BaseException as err:  # noqa: BLE001 - re-raised in the main thread
                errors.append(err)
            finally:
                stop.set()

        spinner = threading.Thread(target=loop, name='ros_spin', daemon=True)
        spinner.start()
        try:
            status = spin.foreground(stop)  # type: ignore[misc]
        finally:
            stop.set()
            if waker is not None:
                waker.trigger()
            spinner.join(timeout=5.0)
            _stop(executor)
            if waker is not None:
                spin.nodes[0].destroy_guard_condition(waker)
    if errors:
        raise errors[0]
    if take_interrupt():   # came after the spinner's last look
        raise KeyboardInterrupt
    return status


def _one_line(name: str, err: BaseException) -> str:
    text = ' '.join(str(err).split()) or type(err).__name__
    return text if text.startswith(f'{name}: ') else f'{name}: {text}'


def run(name: str, args: Sequence[str] | None,
        start: Callable[[Any], Node | Sequence[Node] | Spin], *,
        parse: Callable[[list[str]], Any] | None = None,
        failures: tuple[type[BaseException], ...] = (), exiting: bool | None = None) -> int:
    """Run one executable from its command line to its exit status (see the module text).

    ``name`` is the program's name in messages; ``args`` its arguments without the program
    name (None: ``sys.argv[1:]``); ``parse`` turns the own arguments into the options that
    ``start`` receives (None: no own arguments allowed, ``start`` receives None); ``failures``
    are the exceptions that end the program with one line and exit status 1; ``exiting``:
    the process ends when ``run`` returns (None: when ``args`` is None, as in a console script),
    so SIGINT and SIGTERM are ignored from the end of spinning on.
    """
    program = sys.argv[0] if args is None and sys.argv else name
    own, ros_args = split_ros_args(sys.argv[1:] if args is None else list(args))
    try:
        if parse is not None:
            options = parse(own)
        elif own:
            raise UsageError(f'unexpected arguments {own} (parameters: --ros-args -p '
                             'NAME:=VALUE; remappings: --ros-args -r FROM:=TO)')
        else:
            options = None
    except SystemExit as exc:  # argparse: --help, or the one-line error already printed
        return exc.code if isinstance(exc.code, int) else EXIT_USAGE
    except ValueError as err:
        print(_one_line(name, err), file=sys.stderr, flush=True)
        return EXIT_USAGE
    try:
        _init_quietly([program, *ros_args])
    except UnknownROSArgsError as err:
        print(f'{name}: unknown ROS arguments {err}', file=sys.stderr, flush=True)
        return EXIT_USAGE
    except RCLError as err:
        text = str(err).split(', at ')[0]
        print(f'{name}: bad --ros-args: {text}', file=sys.stderr, flush=True)
        return EXIT_USAGE
    spin: Spin | None = None
    status: int | None = EXIT_OK
    # From start to shutdown Ctrl-C is only noted (Ctrl-C while starting: start, then stop and
    # on_exit); only the spin loops act on it, at their own points (see the module text).
    with deferred_here():
        try:
            try:
                made = start(options)
            except (ValueError, ParameterException) as err:
                print(_one_line(name, err), file=sys.stderr, flush=True)
                return EXIT_USAGE
            spin = made if isinstance(made, Spin) else Spin(
                [made] if isinstance(made, Node) else list(made))
            status = _spin_and_finish(spin)
        except (KeyboardInterrupt, ExternalShutdownException):
            status = EXIT_OK
        except failures as err:  # noqa: B030 - a tuple of exception classes
            print(_one_line(name, err), file=sys.stderr, flush=True)
            status = EXIT_FAILURE
        finally:
            mark_stopping()   # a Ctrl-C from here on cannot cut destroy or shutdown
            if args is None if exiting is None else exiting:
                signal.signal(signal.SIGINT, signal.SIG_IGN)
                signal.signal(signal.SIGTERM, signal.SIG_IGN)
                _bound_teardown()
            if spin is not None:
                for node in spin.nodes:
                    node.destroy_node()
            rclpy.try_shutdown()
    return EXIT_OK if status is None else status


def _bound_teardown() -> None:
    """Dump every thread's stack and exit 1 if the process still runs ``TEARDOWN_LIMIT_S`` on."""
    try:
        faulthandler.dump_traceback_later(TEARDOWN_LIMIT_S, exit=True, file=sys.__stderr__)
    except (AttributeError, OSError, ValueError):   # no usable stderr: end unbounded
        pass


def _spin_and_finish(spin: Spin) -> int | None:
    """Spin as ``spin`` says, then call its ``on_exit``; return the exit status."""
    status: int | None = None
    ending = Ending(interrupted=True)
    try:
        if take_interrupt():   # Ctrl-C or SIGTERM came while the nodes were being built
            pass
        elif spin.foreground is not None:
            status = _spin_beside(spin)
            ending = Ending(interrupted=False)
        else:
            interrupted = spin_nodes(spin.nodes, spin.threads, until=spin.until,
                                     after_step=spin.after_step, wake=spin.wake)
            ending = Ending(interrupted=interrupted)
    except (KeyboardInterrupt, ExternalShutdownException):
        ending = Ending(interrupted=True)
    except spin.catch as err:  # noqa: B030 - a tuple of exception classes
        ending = Ending(interrupted=False, error=err)
    mark_stopping()   # spinning is over: a second Ctrl-C is only noted, on_exit runs whole
    if spin.on_exit is not None:
        result = spin.on_exit(ending)
        take_interrupt()   # ... and is not left over for a later spin in this process
        if result is not None:
            status = result
    return status


def run_node(factory: Callable[[], Node], args: Sequence[str] | None = None,
             name: str = 'node', threads: int = 2) -> int:
    """Run the single node ``factory()`` that takes no own arguments (see ``run``).

    ``threads``: executor threads (1: a ``SingleThreadedExecutor`` in the main thread).
    """
    return run(name, args, lambda _options: Spin([factory()], threads=threads))
