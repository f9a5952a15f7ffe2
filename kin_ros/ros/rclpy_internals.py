"""The one module that uses rclpy and rosidl below their public API.

Checked against ROS 2 Jazzy: rclpy 7.1.5 (``share/rclpy/package.xml``; wheel 7.1.6),
rosidl_generator_py 0.22.2, common_interfaces 5.3.6. Each touch names the behaviour it relies
on; ``test/ros/test_rclpy_internals.py`` fails when a release changes one of them.

- ``drain``: take the messages already queued on a subscription in one go
  (``Subscription.handle.take_message``). rclpy's executors take one message per subscription
  per wait-set rebuild; under a burst that rebuild costs more than the message, so the
  transform listener, the simulators' ``cmd_vel``, the recorder and the ``kin_ros topic``
  commands take the backlog themselves.
- ``SubscriptionPoller``: one reusable rcl wait set (``_rclpy.WaitSet``) over subscriptions.
- ``PolledGroup``: a callback group the executor leaves out of its wait set.
- ``raw_publisher``: publish CDR bytes without ``Publisher.publish``'s checks
  (``Publisher.handle.publish_raw``).
- ``transform_stamped`` / ``transform_stamped_values``: build and read ``TransformStamped``
  through rosidl's slots (``_sec``, ``_check_fields``, ...), 20 times cheaper than the
  generated constructors and properties.
- ``RCLError``, ``UnknownROSArgsError``: what ``rclpy.init`` raises for malformed
  ``--ros-args`` (not exported by rclpy's public modules).
- ``stop_executor_threads``: wait for the callbacks still running in a
  ``MultiThreadedExecutor``'s thread pool (``executor._executor``).
- ``detach_time_source``: drop the ``/clock`` subscription of a node's time source
  (``node._time_source._clock_sub``).
- ``declare_quietly``: declare a parameter without a ``/parameter_events`` message
  (``node._descriptors``, ``node._parameters``).

When rclpy or rosidl changes these, this file is the only one to fix.
"""

from __future__ import annotations

import os
import time
from typing import Any, Callable

from builtin_interfaces.msg import Time as TimeMsg
from geometry_msgs.msg import Quaternion as QuaternionMsg
from geometry_msgs.msg import Transform as TransformMsg
from geometry_msgs.msg import TransformStamped, Vector3
from rclpy.callback_groups import CallbackGroup
from rclpy.context import Context
from rclpy.exceptions import InvalidHandle
from rclpy.executors import Executor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.publisher import Publisher
from rclpy.subscription import Subscription
from std_msgs.msg import Header

__all__ = ['FIELD_CHECKS', 'PolledGroup', 'RCLError', 'SubscriptionPoller',
           'UnknownROSArgsError', 'declare_quietly', 'detach_time_source', 'drain',
           'raw_publisher', 'stop_executor_threads', 'transform_stamped',
           'transform_stamped_values']

RCLError = _rclpy.RCLError
UnknownROSArgsError = _rclpy.UnknownROSArgsError

_NS_PER_S = 1_000_000_000
#: rosidl's switch for field checks in generated message classes, read once at import as the
#: generated modules read it (``ros_python_check_fields``).
FIELD_CHECKS = os.getenv('ROS_PYTHON_CHECK_FIELDS', default='') == '1'
_new = object.__new__


# -- subscriptions --------------------------------------------------------------------------

def drain(sub: Subscription, callback: Callable[[Any, Any], object], limit: int, *,
          context: Context, budget_s: float | None = None) -> int:
    """Take up to ``limit`` queued messages of ``sub``, calling ``callback(msg, info)`` for each.

    ``msg`` is a message object, or the CDR bytes for a raw subscription; ``info`` is rclpy's
    message info dict (``source_timestamp``, ``received_timestamp`` in ns, ...). ``budget_s``
    (steady-clock seconds) ends the drain once spent, so that a queue refilled as fast as it
    is taken does not hold the executor: its timers and other callbacks run in between.
    Returns how many were taken; a subscription destroyed meanwhile ends the drain (no
    error), and so does a failing take once ``context`` (the node's) has shut down; with
    ``context`` still up a failing take raises ``RCLError``. Exceptions of ``callback``
    propagate.

    Relies on ``Subscription.handle`` (the ``_rclpy.Subscription``, a context manager that
    holds it alive) and its ``take_message(msg_type, raw) -> (msg, info) | None``, which
    ``Executor._take_subscription`` calls.
    """
    taken = 0
    now = time.monotonic
    end = None if budget_s is None else now() + budget_s
    try:
        handle = sub.handle
        with handle:
            take = handle.take_message
            msg_type, raw = sub.msg_type, sub.raw
            while taken < limit:
                try:
                    item = take(msg_type, raw)
                except RCLError:
                    if context.ok():
                        raise   # not a shutdown: a failing take must not look like silence
                    break   # the context shut down meanwhile
                if item is None:
                    break
                callback(item[0], item[1])
                taken += 1
                if end is not None and now() >= end:
                    break
    except InvalidHandle:  # destroyed while shutting down
        pass
    return taken


class SubscriptionPoller:
    """One reusable rcl wait set over subscriptions: which have messages queued.

    ``ready(timeout_ns)`` waits at most ``timeout_ns`` (0: a poll) and returns the
    subscriptions (as given) with a message ready. The subscriptions' callbacks never run in
    an executor (put them in a ``PolledGroup``, take them with ``drain``); one wait over all
    of them replaces the executor's rebuild of its wait set over every entity at every
    wake-up.

    Relies on ``_rclpy.WaitSet(subscriptions, guards, timers, clients, services, events,
    context.handle)`` with ``clear_entities``, ``add_subscription(handle)``, ``wait(ns)`` and
    ``get_ready_entities('subscription')`` returning the ready handles' ``pointer`` values,
    as ``Executor._wait_for_ready_callbacks`` uses them.
    """

    def __init__(self, subs: list[Subscription], context: Context) -> None:
        self._subs = list(subs)
        self._by_pointer = {s.handle.pointer: s for s in self._subs}
        self._context = context
        self._wait_set = _rclpy.WaitSet(len(self._subs), 0, 0, 0, 0, 0, context.handle)

    def ready(self, timeout_ns: int = 0) -> list[Subscription]:
        """Return the subscriptions with a queued message (empty on timeout or shutdown)."""
        ws = self._wait_set
        try:
            with self._context.handle:
                ws.clear_entities()
                for sub in self._subs:
                    ws.add_subscription(sub.handle)
                ws.wait(timeout_ns)
                pointers = ws.get_ready_entities('subscription')
        except (RCLError, InvalidHandle):   # the context shut down meanwhile
            return []
        by_pointer = self._by_pointer
        return [by_pointer[p] for p in pointers if p in by_pointer]


class PolledGroup(CallbackGroup):
    """A callback group the executor never runs: its entities are polled by the node.

    Relies on ``Executor._wait_for_ready_callbacks`` building each wait set from
    ``filter(self.can_execute, node.subscriptions)`` (and the same for timers, services...):
    an entity whose group's ``can_execute`` is False is not waited on at all, so its queued
    messages neither wake the executor nor get taken by it.
    """

    def can_execute(self, entity: Any) -> bool:  # noqa: D102 - CallbackGroup's
        return False

    def beginning_execution(self, entity: Any) -> bool:  # noqa: D102 - CallbackGroup's
        return False

    def ending_execution(self, entity: Any) -> None:  # noqa: D102 - CallbackGroup's
        pass


# -- publishers -----------------------------------------------------------------------------

def raw_publisher(pub: Publisher) -> Callable[[bytes], None]:
    """Return ``publish(cdr_bytes)`` for ``pub``: the serialised message, sent as it is.

    ``Publisher.publish`` accepts bytes too, after entering the handle and two ``isinstance``
    checks; for thousands of messages per step this calls ``Publisher.handle.publish_raw``
    (the ``_rclpy.Publisher`` that ``Publisher.publish`` calls for bytes) directly. The caller
    stops publishing before it destroys ``pub``.
    """
    return pub.handle.publish_raw


# -- messages -------------------------------------------------------------------------------

def transform_stamped(sec: int, nanosec: int, parent: str, child: str,
                      tx: float, ty: float, tz: float,
                      qx: float, qy: float, qz: float, qw: float) -> TransformStamped:
    """Return the ``TransformStamped`` the generated constructors build from these values.

    Fills rosidl's slots directly (``_sec``, ``_frame_id``, ``_x``..., ``_check_fields`` =
    False, as the constructors set it without ``ROS_PYTHON_CHECK_FIELDS``): about 1 us
    against 20 us for six nested ``__init__`` calls, each field through its checking setter.
    The caller passes values of the declared types (``str`` ids, ``float`` components,
    ``int`` stamp parts in range) and takes the constructors instead when ``FIELD_CHECKS``.
    Relies on the generated classes keeping each field in the slot ``_<field>``.
    """
    stamp = _new(TimeMsg)
    stamp._sec, stamp._nanosec, stamp._check_fields = sec, nanosec, False
    header = _new(Header)
    header._stamp, header._frame_id, header._check_fields = stamp, parent, False
    tr = _new(Vector3)
    tr._x, tr._y, tr._z, tr._check_fields = tx, ty, tz, False
    rot = _new(QuaternionMsg)
    rot._x, rot._y, rot._z, rot._w, rot._check_fields = qx, qy, qz, qw, False
    transform = _new(TransformMsg)
    transform._translation, transform._rotation, transform._check_fields = tr, rot, False
    msg = _new(TransformStamped)
    msg._header, msg._child_frame_id, msg._transform, msg._check_fields = (
        header, child, transform, False)
    return msg


def transform_stamped_values(msg: Any) -> tuple[tuple[float, ...], str, str, int] | None:
    """Return ``((qw, qx, qy, qz, tx, ty, tz), parent, child, stamp_ns)`` read from the slots.

    About 1.5 times cheaper than the generated properties (the insert path of every
    ``/tf`` message). None for an object without rosidl's slots (the caller then reads the
    public fields). Relies on the slots ``_<field>`` as ``transform_stamped`` does.
    """
    try:
        tr, header = msg._transform, msg._header
        r, t, stamp = tr._rotation, tr._translation, header._stamp
        return ((r._w, r._x, r._y, r._z, t._x, t._y, t._z), header._frame_id,
                msg._child_frame_id, stamp._sec * _NS_PER_S + stamp._nanosec)
    except AttributeError:
        return None


# -- executors, time sources, parameters ---------------------------------------------------

def stop_executor_threads(executor: Executor) -> None:
    """Wait for the callbacks still running in ``executor``'s worker threads (if it has any).

    Call it after spinning has stopped and before ``executor.shutdown()``: rclpy 7's
    ``Executor.shutdown`` tests the flag it has just set instead of waiting, then destroys its
    guard condition, which a callback still finishing then triggers. Relies on
    ``MultiThreadedExecutor._executor``, the ``ThreadPoolExecutor`` its callbacks run in.
    """
    pool = getattr(executor, '_executor', None)
    if pool is not None:
        pool.shutdown(wait=True)


def detach_time_source(node: Any) -> None:
    """Destroy the ``/clock`` subscription that ``use_sim_time`` gave ``node``'s time source.

    For nodes whose time comes from elsewhere (a fleet's one clock): the parameter stays
    as set, the node's own clock no longer follows ``/clock``. Relies on
    ``Node._time_source`` (a ``TimeSource``) keeping that subscription in ``_clock_sub``,
    re-created only when ``use_sim_time`` changes.
    """
    source = node._time_source
    sub = source._clock_sub
    if sub is not None:
        node.destroy_subscription(sub)
        source._clock_sub = None


def declare_quietly(node: Any, name: str, value: Any, descriptor: Any) -> None:
    """Declare a parameter on ``node`` without a ``/parameter_events`` message.

    ``descriptor`` must be complete (its ``type`` set, as ``describe_parameters`` returns
    it). For mirrors of parameters another node has declared (and announced) already.
    Relies on ``Node._descriptors`` and ``Node._parameters`` (name -> descriptor, name ->
    ``Parameter``) being what ``get_parameter``, ``describe_parameters``, ``list_parameters``
    and ``set_parameters`` read.
    """
    from rclpy.parameter import Parameter
    node._descriptors[name] = descriptor
    node._parameters[name] = Parameter(name, value=value)
