"""TransformBuffer: a time-aware tree of transforms with tf2 ``BufferCore``'s semantics.

One cache per child frame holds ``T_parent_child`` samples stamped in integer nanoseconds.
A lookup walks from both frames towards the root at the requested time, interpolating each
dynamic link (lerp + shortest-arc slerp) and composing plain float tuples; the result is
``T_target_source``, which maps source coordinates into the target frame.
"""

from collections.abc import Callable, Iterable
import logging
from math import inf, sqrt
import operator
import threading
import time

import numpy as np

from kin_ros.geometry import Transform
from kin_ros.tree import vectorised as vec
from kin_ros.tree.cache import DynamicCache, StaticCache, format_stamp
from kin_ros.tree.exceptions import (
    BackwardExtrapolationException,
    ConnectivityException,
    ExtrapolationException,
    InvalidArgumentException,
    LookupException,
    TimeoutException,
    TransformException,
)
from kin_ros.tree.introspection import FrameInfo
from kin_ros.tree.pose_tuple import IDENTITY, PoseTuple, compose, rotation_matrix, tf2_sign
from kin_ros.tree.rejection import Rejection, RejectionCode
from kin_ros.tree.stamped import LookupResult
from kin_ros.tree.waiting import DEADLINES, Waiter
from kin_ros.tree.walk import CACHES, LATEST, LATEST_OR_NONE, PATH, POSE, build

_log = logging.getLogger('kin_ros.tree')

#: tf2's ``QUATERNION_NORMALIZATION_TOLERANCE``: a quaternion with ``|‖q‖² − 1|`` at or above
#: this is refused, closer it is normalised. (tf2 Jazzy applies its check after its matrix
#: round trip has normalised the quaternion, so it in fact accepts any non-zero one; kin_ros
#: applies the check tf2's code states, to the quaternion as sent.)
QUATERNION_NORM_TOLERANCE = 1e-2
#: A blocking wait whose thread is the only one that could deliver transforms (see
#: :meth:`TransformBuffer.add_feeder`) calls the feeders this often, seconds.
FEED_PERIOD_S = 0.005
#: A stamp further than this ahead of the wall clock is refused (``TF_FUTURE_DATA``): it can
#: only be garbage (a corrupted header), and accepted it would make every later good sample
#: of its frame "old data". A year leaves room for simulators running faster than real time.
MAX_FUTURE_NS = 365 * 24 * 3600 * 10**9

Listener = Callable[[str, str, int, bool], None]


def _frame_arg(frame: object, fn: str, arg: str) -> str:
    """Validate a frame id given to a lookup and strip one leading '/'."""
    if frame.__class__ is not str:
        if not isinstance(frame, str):
            raise InvalidArgumentException(
                f'Invalid argument {frame!r} passed to {fn} argument {arg} - frame ids must be '
                f'strings')
    if frame[:1] == '/':
        if len(frame) == 1:
            raise InvalidArgumentException(
                f'Invalid argument "/" passed to {fn} argument {arg} - frame ids cannot be '
                'empty once the leading slash is stripped')
        return frame[1:]
    if not frame:
        raise InvalidArgumentException(
            f'Invalid argument "" passed to {fn} argument {arg} - in tf2 frame_ids cannot be '
            f'empty')
    return frame


def _time_arg(t: object, fn: str) -> int:
    """Validate a time in integer nanoseconds (0 means latest)."""
    if t.__class__ is not int:
        if isinstance(t, bool):
            raise InvalidArgumentException(f'{fn}: time must be integer nanoseconds, got {t!r}')
        try:
            t = operator.index(t)
        except TypeError:
            raise InvalidArgumentException(
                f'{fn}: time must be integer nanoseconds (0 for latest), got {t!r}') from None
    if t < 0:
        raise InvalidArgumentException(f'{fn}: time must be >= 0 ns (0 for latest), got {t}')
    return t


def _suffix(source: str, target: str) -> str:
    return f', when looking up transform from frame [{source}] to frame [{target}]'


class TransformBuffer:
    """A thread-safe buffer of time-stamped transforms forming a tree (tf2's ``BufferCore``).

    ``cache_time_ns``: how far behind each dynamic frame's newest sample data is kept (ns).
    All methods may be called from any thread; inserts and lookups are serialised by one lock,
    so a lookup never sees a half-applied insert.
    """

    def __init__(self, cache_time_ns: int = 10 * 10**9,
                 max_future_ns: int | None = MAX_FUTURE_NS) -> None:
        """Create an empty buffer keeping ``cache_time_ns`` nanoseconds of dynamic history.

        Inserts stamped more than ``max_future_ns`` ahead of the wall clock are refused
        (``None``: no limit, as tf2).
        """
        cache_time_ns = operator.index(cache_time_ns)
        if cache_time_ns <= 0:
            raise ValueError(f'cache_time_ns must be > 0, got {cache_time_ns}')
        self.cache_time_ns = cache_time_ns
        self.max_future_ns = None if max_future_ns is None else operator.index(max_future_ns)
        # A lower bound of wall clock + max_future_ns, refreshed only when a stamp exceeds it.
        self._future_limit = 0 if max_future_ns is not None else inf
        self._lock = threading.Lock()
        self._cond = threading.Condition(self._lock)
        self._caches: dict[str, DynamicCache | StaticCache] = {}
        # Frames named as a parent, with the number of caches naming them.
        self._parent_refs: dict[str, int] = {}
        self._waiters = 0
        self._listeners: list[Listener] = []
        self._changes = 0
        self._last_rejection: Rejection | None = None
        self._rejection_listeners: list[Callable[[Rejection], None]] = []
        #: Refused inserts by :class:`RejectionCode` (equal to ``'TF_OLD_DATA'``, ...).
        self.rejection_counts: dict[RejectionCode, int] = {}
        self._warned: set[tuple[RejectionCode, str]] = set()
        self._async: list[Waiter] = []
        self._feeders: list[Callable[[], bool]] = []

    # ------------------------------------------------------------------ inserting
    def set_transform(self, T_parent_child: Transform, parent: str, child: str, stamp_ns: int,
                      static: bool = False, authority: str = '') -> bool:
        """Insert ``T_parent_child`` (maps child coordinates into parent) at ``stamp_ns``.

        Returns True if stored. Never raises: a refused transform returns False, leaves the
        buffer unchanged, is logged on the ``kin_ros.tree`` logger and reaches the rejection
        listeners as a :class:`~kin_ros.tree.Rejection` (see :meth:`insert_tuple`).
        """
        try:
            q = T_parent_child.rotation
            tx, ty, tz = T_parent_child.translation
            pose = (float(q.w), float(q.x), float(q.y), float(q.z),
                    float(tx), float(ty), float(tz))
        except Exception as exc:  # noqa: BLE001 - never raise from an insert
            self._reject(
                RejectionCode.BAD_INPUT,
                f'TF_BAD_INPUT: Ignoring transform for child_frame_id "{child}" from authority '
                f'"{authority}" because it is not a Transform with a quaternion rotation and a '
                f'3-vector translation ({type(exc).__name__}: {exc})', child)
            return False
        return self.insert_tuple(pose, parent, child, stamp_ns, static, authority) is None

    def set_transform_tuple(self, pose: tuple, parent: str, child: str, stamp_ns: int,
                            static: bool = False, authority: str = '') -> bool:
        """Insert ``T_parent_child`` given as ``(qw, qx, qy, qz, tx, ty, tz)`` floats.

        The same rules as :meth:`set_transform`, without building a ``Transform`` first.
        """
        try:
            return self._set(pose, parent, child, stamp_ns, static, authority) is None
        except Exception as exc:  # noqa: BLE001 - an insert never raises
            self._bad_input(exc, child, authority)
            return False

    def insert_tuple(self, pose: tuple, parent: str, child: str, stamp_ns: int,
                     static: bool = False, authority: str = '') -> Rejection | None:
        """Insert as :meth:`set_transform_tuple`; return None if stored, else the Rejection.

        The refusal is the value of this call, in this thread (the path a message listener
        takes to react to its own refused insert).
        """
        try:
            return self._set(pose, parent, child, stamp_ns, static, authority)
        except Exception as exc:  # noqa: BLE001 - an insert never raises
            return self._bad_input(exc, child, authority)

    def _bad_input(self, exc: Exception, child: object, authority: str) -> Rejection:
        return self._reject(
            RejectionCode.BAD_INPUT,
            f'TF_BAD_INPUT: Ignoring transform for child_frame_id "{child}" from authority '
            f'"{authority}": {type(exc).__name__}: {exc}', child)

    def _set(self, pose: tuple, parent: str, child: str, stamp_ns: int, static: bool,
             authority: str) -> Rejection | None:
        try:
            qw, qx, qy, qz, tx, ty, tz = pose
            if parent.__class__ is not str or child.__class__ is not str:
                if not (isinstance(parent, str) and isinstance(child, str)):
                    return self._reject(
                        RejectionCode.BAD_INPUT,
                        f'TF_BAD_INPUT: Ignoring transform from authority "{authority}" because '
                        f'frame ids must be strings, got {parent!r} -> {child!r}', child)
            if parent[:1] == '/':
                parent = parent[1:]
            if child[:1] == '/':
                child = child[1:]
            if child == parent:
                return self._reject(
                    RejectionCode.SELF_TRANSFORM,
                    f'TF_SELF_TRANSFORM: Ignoring transform from authority "{authority}" with '
                    f'frame_id and child_frame_id "{child}" because they are the same', child)
            if not child:
                return self._reject(
                    RejectionCode.NO_CHILD_FRAME_ID,
                    f'TF_NO_CHILD_FRAME_ID: Ignoring transform from authority "{authority}" '
                    f'because child_frame_id not set', child)
            if not parent:
                return self._reject(
                    RejectionCode.NO_FRAME_ID,
                    f'TF_NO_FRAME_ID: Ignoring transform with child_frame_id "{child}" from '
                    f'authority "{authority}" because frame_id not set', child)
            if stamp_ns.__class__ is not int:
                if isinstance(stamp_ns, bool):
                    raise TypeError('a bool is not a stamp')
                stamp_ns = operator.index(stamp_ns)
            if stamp_ns < 0:
                return self._reject(
                    RejectionCode.BAD_STAMP,
                    f'TF_BAD_STAMP: Ignoring transform for child_frame_id "{child}" from '
                    f'authority "{authority}" because its stamp {stamp_ns} ns is negative', child)
            if stamp_ns > self._future_limit:
                self._future_limit = time.time_ns() + self.max_future_ns
                if stamp_ns > self._future_limit:
                    return self._reject(
                        RejectionCode.FUTURE_DATA,
                        f'TF_FUTURE_DATA: Ignoring transform for child_frame_id "{child}" from '
                        f'authority "{authority}" because its stamp {format_stamp(stamp_ns)} is '
                        f'more than {self.max_future_ns / 86400e9:g} days ahead of the wall '
                        f'clock ({format_stamp(time.time_ns())})', child)
            if (qw.__class__ is not float or qx.__class__ is not float
                    or qy.__class__ is not float or qz.__class__ is not float
                    or tx.__class__ is not float or ty.__class__ is not float
                    or tz.__class__ is not float):  # floats as they come are kept (7 calls saved)
                qw, qx, qy, qz = float(qw), float(qx), float(qy), float(qz)
                tx, ty, tz = float(tx), float(ty), float(tz)
        except (TypeError, ValueError, OverflowError) as exc:
            return self._reject(
                RejectionCode.BAD_INPUT,
                f'TF_BAD_INPUT: Ignoring transform for child_frame_id "{child}" from authority '
                f'"{authority}": {type(exc).__name__}: {exc}', child)
        # inf * 0 and nan * 0 are nan: one test for all seven values.
        if (qw * 0.0 + qx * 0.0 + qy * 0.0 + qz * 0.0 + tx * 0.0 + ty * 0.0 + tz * 0.0) != 0.0:
            return self._reject(
                RejectionCode.NAN_INPUT,
                f'TF_NAN_INPUT: Ignoring transform for child_frame_id "{child}" from authority '
                f'"{authority}" because of a nan or infinite value in the transform '
                f'({tx} {ty} {tz}) ({qw} {qx} {qy} {qz})', child)
        n2 = qw * qw + qx * qx + qy * qy + qz * qz
        d = n2 - 1.0
        if d > 4.5e-16 or d < -4.5e-16:  # beyond the rounding of a unit quaternion
            norm = sqrt(n2)
            if not abs(n2 - 1.0) < QUATERNION_NORM_TOLERANCE:
                what = 'a zero quaternion' if n2 == 0.0 else f'a quaternion of norm {norm:.6g}'
                return self._reject(
                    RejectionCode.DENORMALIZED_QUATERNION,
                    f'TF_DENORMALIZED_QUATERNION: Ignoring transform for child_frame_id '
                    f'"{child}" from authority "{authority}" because of {what} in the transform '
                    f'(w x y z: {qw} {qx} {qy} {qz}); a rotation needs a unit quaternion', child)
            s = 1.0 / norm
            qw, qx, qy, qz = qw * s, qx * s, qy * s, qz * s
        static = bool(static)
        entry = (parent, (qw, qx, qy, qz, tx, ty, tz))
        refused = None
        with self._lock:
            caches = self._caches
            cache = caches.get(child)
            if cache is not None and cache.static is static and parent in cache.parents:
                # The usual insert, a link the tree already has: no cycle can close. One call
                # prunes, checks the window and inserts.
                lost = cache.add(stamp_ns, entry)
                if lost is None:
                    if pruned := cache.prune():
                        self._drop_refs(pruned)  # tf2 prunes first, also when it then refuses
                    refused = self._old_data(child, stamp_ns, authority,
                                             cache.rejects(stamp_ns))
            else:  # a new frame, a new parent of a frame, or the wrong kind
                fresh = cache is None
                if fresh:
                    cache = StaticCache() if static else DynamicCache(self.cache_time_ns)
                elif not static and (pruned := cache.prune()):
                    self._drop_refs(pruned)
                if cache.static is not static:
                    kind, was = ('static', 'dynamic') if static else ('dynamic', 'static')
                    refused = (
                        RejectionCode.KIND_SWITCH,
                        f'TF_KIND_SWITCH: Ignoring {kind} transform for child_frame_id '
                        f'"{child}" from authority "{authority}" because "{child}" is already '
                        f'a {was} frame (from authority "{cache.authority}"); a frame is either '
                        f'static or dynamic')
                elif not fresh and (why := cache.rejects(stamp_ns)) is not None:
                    refused = self._old_data(child, stamp_ns, authority, why)
                elif self._is_ancestor(child, parent):
                    refused = (
                        RejectionCode.CYCLE,
                        f'TF_CYCLE: Ignoring transform from authority "{authority}" with '
                        f'frame_id "{parent}" and child_frame_id "{child}" because "{child}" is '
                        f'already an ancestor of "{parent}": the transform would close a cycle')
                else:
                    lost = cache.insert(stamp_ns, entry)
                    if fresh:
                        caches[child] = cache
                    refs = self._parent_refs
                    refs[parent] = refs.get(parent, 0) + 1
            if refused is None:
                cache.authority = authority
                if lost:
                    self._drop_refs(lost)
                self._changes += 1
                if self._waiters:
                    self._cond.notify_all()
        if refused is not None:
            return self._reject(*refused, child)
        if self._listeners:
            self._notify(parent, child, stamp_ns, static)
        if self._async:
            self._poll_waiters()
        return None

    @staticmethod
    def _old_data(child: str, stamp_ns: int, authority: str,
                  why: str) -> tuple[RejectionCode, str]:
        return (RejectionCode.OLD_DATA,
                f'TF_OLD_DATA ignoring data from the past for frame {child} at time '
                f'{format_stamp(stamp_ns)} according to authority {authority}: {why}')

    def reject(self, code: RejectionCode, frame: str, text: str) -> Rejection:
        """Refuse an insert decided outside the buffer (e.g. an adapter given no message).

        Counted, logged and delivered to the rejection listeners as the buffer's own refusals.
        """
        return self._reject(RejectionCode(code), text, frame)

    def _reject(self, code: RejectionCode, text: str, child: object = '') -> Rejection:
        """Record, log and announce a refused insert; return it as a :class:`Rejection`.

        WARNING the first time per (code, child), then DEBUG: a publisher stuck on bad data
        repeats it at its rate; the first warning says why, the repeats are counted in
        :attr:`rejection_counts`.
        """
        frame = child if isinstance(child, str) else repr(child)
        rejection = Rejection(code, frame, text)
        self._last_rejection = rejection
        counts = self.rejection_counts
        counts[code] = counts.get(code, 0) + 1
        key = (code, frame)
        warned = self._warned
        if key in warned:
            _log.debug(text)
        else:
            if len(warned) < 10_000:
                warned.add(key)
            _log.warning(text)
        for cb in list(self._rejection_listeners):
            try:
                cb(rejection)
            except Exception:  # noqa: BLE001 - a listener must not break inserts
                _log.exception('kin_ros.tree rejection listener %r raised', cb)
        return rejection

    @property
    def last_rejection(self) -> str | None:
        """Deprecated: the text of the latest refusal of any thread (None before the first).

        Use the :class:`Rejection` that :meth:`insert_tuple` returns, or
        :meth:`add_rejection_listener`: this attribute is shared between all inserting threads.
        """
        rejection = self._last_rejection
        return None if rejection is None else rejection.text

    def add_rejection_listener(self, callback: Callable[[Rejection], None]) -> None:
        """Call ``callback(rejection)`` after every refused insert, in the inserting thread.

        Called outside the buffer's lock; a callback that raises is logged and skipped.
        """
        self._rejection_listeners.append(callback)

    def remove_rejection_listener(self, callback: Callable[[Rejection], None]) -> None:
        """Stop calling ``callback`` (no error if it was not registered)."""
        try:
            self._rejection_listeners.remove(callback)
        except ValueError:
            pass

    def _drop_refs(self, lost: Iterable[str]) -> None:
        refs = self._parent_refs
        for p in lost:
            n = refs[p] - 1
            if n:
                refs[p] = n
            else:
                del refs[p]

    def _is_ancestor(self, frame: str, of: str) -> bool:
        """Say whether ``frame`` is reachable upwards from ``of`` through any cached parent."""
        caches = self._caches
        stack = [of]
        seen = {of}
        while stack:
            f = stack.pop()
            if f == frame:
                return True
            c = caches.get(f)
            if c is not None:
                for p in c.parents:
                    if p not in seen:
                        seen.add(p)
                        stack.append(p)
        return False

    def _notify(self, parent: str, child: str, stamp_ns: int, static: bool) -> None:
        for cb in list(self._listeners):
            try:
                cb(parent, child, stamp_ns, static)
            except Exception:  # noqa: BLE001 - a listener must not break inserts
                _log.exception('kin_ros.tree listener %r raised', cb)

    def add_listener(self, callback: Listener) -> None:
        """Call ``callback(parent, child, stamp_ns, static)`` after every accepted insert.

        Callbacks run in the inserting thread, outside the buffer's lock.
        """
        self._listeners.append(callback)

    def remove_listener(self, callback: Listener) -> None:
        """Stop calling ``callback``."""
        self._listeners.remove(callback)

    @property
    def change_count(self) -> int:
        """Count of accepted inserts (and clears) since creation: cheap change detection."""
        return self._changes

    def clear(self, include_static: bool = False) -> None:
        """Drop all dynamic data (e.g. after a clock jump); static transforms stay.

        ``include_static=True`` empties the buffer completely.
        """
        with self._lock:
            for child in [c for c, cache in self._caches.items()
                          if include_static or not cache.static]:
                cache = self._caches.pop(child)
                self._drop_refs(cache.parents)
            self._changes += 1
            self._cond.notify_all()

    # ------------------------------------------------------------------ looking up
    def lookup_transform(self, target: str, source: str, time_ns: int = 0) -> LookupResult:
        """Return ``T_target_source`` at ``time_ns`` (0: the latest common time of the path).

        Raises LookupException (unknown frame), ConnectivityException (different trees),
        ExtrapolationException (time outside a link's data), InvalidArgumentException.
        """
        target = _frame_arg(target, 'lookupTransform', 'target_frame')
        source = _frame_arg(source, 'lookupTransform', 'source_frame')
        if time_ns.__class__ is not int or time_ns < 0:
            time_ns = _time_arg(time_ns, 'lookup_transform')
        with self._lock:
            if target == source:  # tf2: a frame to itself is identity, known or not
                return LookupResult._from_pose(
                    IDENTITY, time_ns or self._latest_stamp(target), target, source)
            t = time_ns or self._walk_latest(target, source, 0, 'lookupTransform')
            pose = self._walk_pose(target, source, t, 'lookupTransform')
        return LookupResult._from_pose(pose, t, target, source)

    def lookup_transform_full(self, target: str, target_time_ns: int, source: str,
                              source_time_ns: int, fixed: str) -> LookupResult:
        """Return ``T_target(target_time)_source(source_time)`` through a fixed frame.

        ``lookup(target <- fixed @ target_time) * lookup(fixed <- source @ source_time)``: e.g.
        where an object seen by one robot at one time is for another robot at another time.
        ``stamp_ns`` of the result is the target time used.
        """
        fn = 'lookupTransform'
        target = _frame_arg(target, fn, 'target_frame')
        source = _frame_arg(source, fn, 'source_frame')
        fixed = _frame_arg(fixed, fn, 'fixed_frame')
        target_time_ns = _time_arg(target_time_ns, 'lookup_transform_full')
        source_time_ns = _time_arg(source_time_ns, 'lookup_transform_full')
        with self._lock:
            self._require(fn, target, source, fixed)
            fs, _ = self._lookup_locked(fixed, source, source_time_ns)
            tf, t = self._lookup_locked(target, fixed, target_time_ns)
        return LookupResult._from_pose(tf2_sign(compose(tf, fs)), t, target, source)

    def _lookup_locked(self, target: str, source: str, time_ns: int) -> tuple[PoseTuple, int]:
        """Return ``(T_target_source, time used)`` of known frames (0: latest common time)."""
        if target == source:
            return IDENTITY, time_ns or self._latest_stamp(target)
        t = time_ns or self._walk_latest(target, source, 0, 'lookupTransform')
        return self._walk_pose(target, source, t, 'lookupTransform'), t

    def can_transform(self, target: str, source: str, time_ns: int = 0, *,
                      return_reason: bool = False) -> bool | tuple[bool, str]:
        """Say whether :meth:`lookup_transform` would succeed now.

        With ``return_reason=True`` return ``(ok, reason)``, ``reason`` being the message the
        lookup would raise ('' when it succeeds).
        """
        if not return_reason:
            try:
                return self._can(target, source, time_ns)
            except TransformException:  # malformed arguments
                return False
        try:
            self.lookup_transform(target, source, time_ns)
        except TransformException as exc:
            return False, str(exc)
        return True, ''

    def _can(self, target: str, source: str, time_ns: int) -> bool:
        """Walk the path as a lookup does, checking data, without interpolating or composing."""
        target = _frame_arg(target, 'canTransform', 'target_frame')
        source = _frame_arg(source, 'canTransform', 'source_frame')
        if time_ns.__class__ is not int or time_ns < 0:
            time_ns = _time_arg(time_ns, 'can_transform')
        if target == source:
            return True
        with self._lock:
            # Both walks answer False/None where a lookup raises: no error message is built.
            t = time_ns or self._walk_latest_or_none(target, source, 0, 'canTransform')
            return t is not None and self._walk_path(target, source, t, 'canTransform')

    def can_transform_full(self, target: str, target_time_ns: int, source: str,
                           source_time_ns: int, fixed: str, *,
                           return_reason: bool = False) -> bool | tuple[bool, str]:
        """Say whether :meth:`lookup_transform_full` would succeed now."""
        try:
            self.lookup_transform_full(target, target_time_ns, source, source_time_ns, fixed)
        except TransformException as exc:
            return (False, str(exc)) if return_reason else False
        return (True, '') if return_reason else True

    # ------------------------------------------------------------------ waiting
    def add_waiter(self, check: Callable[[], bool], timeout_s: float | None = None,
                   on_timeout: Callable[[], None] | None = None) -> Waiter:
        """Call ``check()`` now and after every accepted insert until it returns True.

        The inserting thread calls it, outside the buffer's lock (so it may look up). If
        ``timeout_s`` seconds (monotonic) pass first, ``on_timeout()`` is called once instead,
        from the deadline thread; None waits as long as it takes. Exactly one of the two ends
        the waiter; ``waiter.cancel()`` ends it silently. A ``check`` that raises ends it
        (logged). This is what futures of ``kin_ros.ros.Buffer`` are built on.
        """
        deadline = None if timeout_s is None else time.monotonic() + max(0.0, float(timeout_s))
        waiter = Waiter(check, deadline, on_timeout, self)
        # Registered before the first check, so an insert in between is not missed.
        with self._lock:
            self._async.append(waiter)
        if waiter.poll():
            self._discard(waiter)
        elif deadline is not None:
            DEADLINES.add(waiter)
        return waiter

    def _poll_waiters(self) -> None:
        for waiter in list(self._async):
            if waiter.poll():
                self._discard(waiter)

    def _discard(self, waiter: Waiter) -> None:
        with self._lock:
            try:
                self._async.remove(waiter)
            except ValueError:
                pass

    def add_feeder(self, feed: Callable[[], bool]) -> None:
        """Let blocking waits deliver transforms themselves when no other thread would.

        A blocking wait calls ``feed()`` before it sleeps; ``feed`` inserts whatever it has
        pending and returns True if the waiting thread is the only one that could deliver
        (e.g. the one thread of a single-threaded executor): the wait then calls it again
        every :data:`FEED_PERIOD_S` instead of only sleeping until an insert.
        """
        self._feeders.append(feed)

    def remove_feeder(self, feed: Callable[[], bool]) -> None:
        """Stop calling ``feed`` (no error if it was not registered)."""
        try:
            self._feeders.remove(feed)
        except ValueError:
            pass

    def wait_until(self, ready: Callable[[], bool], timeout_s: float | None = 1.0) -> bool:
        """Block until ``ready()`` (called without the lock) is true; False after the timeout.

        Sleeps on the buffer's condition, woken by inserts and clears, never polls (except
        through feeders, see :meth:`add_feeder`). ``timeout_s``: None waits as long as it
        takes, 0 checks once. Exceptions of ``ready`` propagate.
        """
        deadline = None if timeout_s is None else time.monotonic() + max(0.0, float(timeout_s))
        while True:
            seen = self._changes
            if ready():
                return True
            remaining = None if deadline is None else deadline - time.monotonic()
            if remaining is not None and remaining <= 0.0:
                return False
            feeding = False
            for feed in list(self._feeders):
                try:
                    feeding = bool(feed()) or feeding
                except Exception:  # noqa: BLE001 - a feeder must not break the wait
                    _log.exception('kin_ros.tree feeder %r raised', feed)
            if self._changes != seen:
                continue
            sleep = remaining
            if feeding:
                sleep = FEED_PERIOD_S if remaining is None else min(remaining, FEED_PERIOD_S)
            with self._lock:
                if self._changes != seen:
                    continue
                self._waiters += 1
                try:
                    self._cond.wait(sleep)
                finally:
                    self._waiters -= 1

    def wait_for_transform(self, target: str, source: str, time_ns: int = 0,
                           timeout_s: float | None = 1.0) -> LookupResult:
        """Block until the lookup succeeds and return it; wakes on inserts, never polls.

        Raises TimeoutException after ``timeout_s`` seconds (None: wait as long as it takes;
        0: try once), ExtrapolationException at once if
        ``time_ns`` has already fallen out of the cache window, InvalidArgumentException for
        malformed arguments.
        """
        target = _frame_arg(target, 'waitForTransform', 'target_frame')
        source = _frame_arg(source, 'waitForTransform', 'source_frame')
        time_ns = _time_arg(time_ns, 'wait_for_transform')
        return self._wait_for(lambda: self.lookup_transform(target, source, time_ns),
                              target, source, (time_ns,), timeout_s)

    def wait_for_transform_full(self, target: str, target_time_ns: int, source: str,
                                source_time_ns: int, fixed: str,
                                timeout_s: float | None = 1.0) -> LookupResult:
        """Block until :meth:`lookup_transform_full` succeeds (as :meth:`wait_for_transform`)."""
        target = _frame_arg(target, 'waitForTransform', 'target_frame')
        source = _frame_arg(source, 'waitForTransform', 'source_frame')
        fixed = _frame_arg(fixed, 'waitForTransform', 'fixed_frame')
        target_time_ns = _time_arg(target_time_ns, 'wait_for_transform_full')
        source_time_ns = _time_arg(source_time_ns, 'wait_for_transform_full')
        return self._wait_for(
            lambda: self.lookup_transform_full(target, target_time_ns, source, source_time_ns,
                                               fixed),
            target, source, (), timeout_s)

    def _wait_for(self, lookup: Callable[[], LookupResult], target: str, source: str,
                  expiring: tuple[int, ...], timeout_s: float | None) -> LookupResult:
        box: dict[str, object] = {}

        def ready() -> bool:
            try:
                box['result'] = lookup()
                return True
            except TransformException as exc:
                box['reason'] = str(exc)
                if expiring and expiring[0] and isinstance(exc, ExtrapolationException):
                    with self._lock:
                        self._raise_if_expired(target, source, expiring[0])
                return False
        if self.wait_until(ready, timeout_s):
            return box['result']
        when = format_stamp(expiring[0]) if expiring and expiring[0] else 'latest'
        raise TimeoutException(
            f'Timed out after {timeout_s:g} s waiting for the transform from frame '
            f'[{source}] to frame [{target}] at time {when}: {box.get("reason", "")}')

    def get_latest_common_time(self, target: str, source: str) -> int:
        """Return the newest time every dynamic link between the frames holds (ns).

        0 when the path is all static (tf2's ``getLatestCommonTime``; for ``target ==
        source`` the frame's own newest stamp). Raises LookupException for an unknown frame,
        ConnectivityException for frames of different trees.
        """
        target = _frame_arg(target, 'getLatestCommonTime', 'target_frame')
        source = _frame_arg(source, 'getLatestCommonTime', 'source_frame')
        with self._lock:
            if target == source:
                self._require('getLatestCommonTime', target, source)
                return self._latest_stamp(target)
            return self._walk_latest(target, source, 0, 'getLatestCommonTime')

    def _raise_if_expired(self, target: str, source: str, time_ns: int) -> None:
        try:
            latest = self._walk_latest(target, source, 0, 'lookupTransform')
        except TransformException:
            return
        if latest and time_ns + self.cache_time_ns < latest:
            raise BackwardExtrapolationException(
                f'Lookup would require extrapolation into the past.  Requested time '
                f'{format_stamp(time_ns)} but the latest data is at time {format_stamp(latest)} '
                f'and the buffer keeps only {self.cache_time_ns * 1e-9:g} s'
                f'{_suffix(source, target)}')

    def transform_points(self, points: object, target: str, source: str,
                         time_ns: int = 0) -> np.ndarray:
        """Map points given in ``source`` (``(N, 3)`` or ``(3,)``, metres) into ``target``."""
        pts = np.asarray(points, dtype=float)
        if pts.shape[-1:] != (3,) or pts.ndim > 2:
            raise InvalidArgumentException(
                f'transform_points: points must have shape (N, 3) or (3,), got {pts.shape}')
        pose = self.lookup_transform(target, source, time_ns)._pose
        R = np.array(rotation_matrix(pose[:4]))
        return pts @ R.T + np.array(pose[4:])

    def lookup_transforms(self, target: str, source: str,
                          times_ns: object) -> tuple[np.ndarray, np.ndarray]:
        """Look ``T_target_source`` up at many stamps at once (vectorised with numpy).

        ``times_ns``: integer nanoseconds, shape ``(N,)``; a 0 means the latest common time.
        Returns ``(quats (N, 4) wxyz, translations (N, 3) metres)``, the same values
        :meth:`lookup_transform` gives per stamp; raises as it does for the first bad stamp.
        """
        target = _frame_arg(target, 'lookupTransform', 'target_frame')
        source = _frame_arg(source, 'lookupTransform', 'source_frame')
        times = np.asarray(times_ns)
        if times.ndim != 1 or (times.size and times.dtype.kind not in 'iu'):
            raise InvalidArgumentException(
                'lookup_transforms: times_ns must be a 1-D array of integer nanoseconds')
        times = times.astype(np.int64, copy=False)
        n = times.shape[0]
        if n and times.min() < 0:
            raise InvalidArgumentException('lookup_transforms: times must be >= 0 ns')
        with self._lock:
            if target == source:
                q = np.zeros((n, 4))
                q[:, 0] = 1.0
                return q, np.zeros((n, 3))
            if n and not times.all():
                latest = self._walk_latest(target, source, 0, 'lookupTransform')
                times = np.where(times == 0, latest, times)
            return self._resolve_many(target, source, times)

    # ------------------------------------------------------------------ the walk
    def _require(self, fn: str, target: str, source: str, fixed: str | None = None) -> None:
        """Raise tf2's LookupException for the first of the frames the buffer does not know."""
        caches, refs = self._caches, self._parent_refs
        if target not in caches and target not in refs:
            raise self._unknown(target, f'{fn} argument target_frame')
        if source not in caches and source not in refs:
            raise self._unknown(source, f'{fn} argument source_frame')
        if fixed is not None and fixed not in caches and fixed not in refs:
            raise self._unknown(fixed, f'{fn} argument fixed_frame')

    def _unknown(self, frame: str, where: str) -> LookupException:
        known = sorted(set(self._caches) | set(self._parent_refs))
        shown = ', '.join(known[:12]) + (', ...' if len(known) > 12 else '')
        return LookupException(
            f'"{frame}" passed to {where} does not exist. '
            f'Known frames: [{shown}]')

    def _latest_stamp(self, frame: str) -> int:
        c = self._caches.get(frame)
        return c.latest_stamp() if c is not None and not c.static else 0

    def _connectivity(self, target: str, source: str) -> ConnectivityException:
        return ConnectivityException(
            f"Could not find a connection between '{target}' and '{source}' because they are "
            f'not part of the same tree. Tf has two or more unconnected trees.')

    def _loop(self) -> LookupException:
        return LookupException(
            'The tf tree is invalid because it contains a loop.\n' + self._frames_as_string())

    # The one walk (kin_ros.tree.walk), built with each query's accumulator. Each takes
    # (target, source, t, fn): two different frames, the time in ns (0: all static, for the
    # latest time any), the tf2 function its errors name.
    #: ``T_target_source`` at ``t`` (tf2's sign); raises tf2's errors.
    _walk_pose = build(POSE)
    #: The latest common time of the path (0: all static); raises tf2's errors.
    _walk_latest = build(LATEST)
    #: As :attr:`_walk_latest`, None where it raises.
    _walk_latest_or_none = build(LATEST_OR_NONE)
    #: Whether every link of the path holds data at ``t``: :meth:`can_transform`.
    _walk_path = build(PATH)
    #: ``(up, down)``: the caches of the path by the newest parents (the vectorised lookup).
    _walk_caches = build(CACHES)

    def _walk_error(self, fn: str, target: str, source: str, t: int, miss: object,
                    loop: bool = False) -> TransformException:
        """Return the error of a walk that failed (the frame-exists check runs only here).

        A walk with an unknown frame always fails (it cannot reach a frame the buffer does
        not know), so :meth:`_require` first: tf2's LookupException; then a loop; then the
        ExtrapolationException of the link ``miss`` without data at ``t``; else
        ConnectivityException (different trees).
        """
        self._require(fn, target, source)
        if loop:
            return self._loop()
        if miss is not None:
            cls, why = miss.miss(t)
            return cls(why + _suffix(source, target))
        return self._connectivity(target, source)

    def _resolve_many(self, target: str, source: str,
                      times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Look the path by the newest parents up at all ``times`` (the batch accumulator)."""
        n = times.shape[0]
        up, down = self._walk_caches(target, source, 0, 'lookupTransform')
        fallback = np.zeros(n, dtype=bool)
        src_q = np.zeros((n, 4))
        src_q[:, 0] = 1.0
        src_t = np.zeros((n, 3))
        for i, cache in enumerate(up):
            q, t = cache.at_many(times, fallback)
            src_q, src_t = (q, t) if i == 0 else vec.compose(q, t, src_q, src_t)
        if down:
            tgt_q = tgt_t = None
            for i, cache in enumerate(down):
                q, t = cache.at_many(times, fallback)
                tgt_q, tgt_t = (q, t) if i == 0 else vec.compose(q, t, tgt_q, tgt_t)
            out_q, out_t = vec.inverse_compose(tgt_q, tgt_t, src_q, src_t)
        else:
            out_q, out_t = np.array(src_q), np.array(src_t)
        out_q = vec.tf2_sign(out_q)
        # Stamps the shared path cannot answer (extrapolation, re-parenting) go the scalar way,
        # which gives the exact tf2 answer or raises its error.
        for j in np.flatnonzero(fallback):
            pose = self._walk_pose(target, source, int(times[j]), 'lookupTransform')
            out_q[j] = pose[:4]
            out_t[j] = pose[4:]
        return out_q, out_t

    # ------------------------------------------------------------------ introspection
    def frames(self) -> list[str]:
        """Return every known frame id (children and parents), sorted."""
        with self._lock:
            return sorted(set(self._caches) | set(self._parent_refs))

    def has_frame(self, frame: str) -> bool:
        """Say whether ``frame`` is known (as a child or a parent)."""
        try:
            frame = _frame_arg(frame, 'has_frame', 'frame')
        except InvalidArgumentException:
            return False
        with self._lock:
            return frame in self._caches or frame in self._parent_refs

    def parent_of(self, frame: str, time_ns: int = 0) -> str | None:
        """Return the parent of ``frame`` at ``time_ns`` (0: newest), None for a root.

        Raises LookupException for an unknown frame, ExtrapolationException if the time is
        outside the frame's data.
        """
        frame = _frame_arg(frame, 'parent_of', 'frame')
        time_ns = _time_arg(time_ns, 'parent_of')
        with self._lock:
            c = self._caches.get(frame)
            if c is None:
                if frame in self._parent_refs:
                    return None
                raise self._unknown(frame, 'parent_of argument frame')
            if time_ns == 0:
                return c.latest_parent()
            e = c.at(time_ns)
            if e is None:
                cls, why = c.miss(time_ns)
                raise cls(why + f' for frame [{frame}]')
            return e[0]

    def latest_stamp_ns(self, frame: str) -> int | None:
        """Return the newest stamp of ``frame``'s own transform (ns), None if it has none."""
        info = self.frame_info(frame)
        return None if info is None else info.latest_stamp_ns

    def frame_info(self, frame: str) -> FrameInfo | None:
        """Return the facts about ``frame``'s transform to its parent, None if it has none."""
        frame = _frame_arg(frame, 'frame_info', 'frame')
        with self._lock:
            c = self._caches.get(frame)
            return None if c is None else FrameInfo.of(frame, c)

    def frame_infos(self) -> dict[str, FrameInfo]:
        """Return :class:`FrameInfo` for every frame that has a parent, by frame id."""
        with self._lock:
            return {f: FrameInfo.of(f, c) for f, c in sorted(self._caches.items())}

    def _frames_as_string(self) -> str:
        return ''.join(f'Frame {f} exists with parent {c.latest_parent()}.\n'
                       for f, c in self._caches.items())

    def all_frames_as_string(self) -> str:
        """Return one line per frame: ``Frame <child> exists with parent <parent>.``."""
        with self._lock:
            return self._frames_as_string()

    def all_frames_as_yaml(self, current_time_ns: int = 0) -> str:
        """Return tf2's YAML view: per frame parent, broadcaster, rate, newest/oldest, length.

        With ``current_time_ns`` each frame also gets ``transform_delay`` (seconds).
        """
        from kin_ros.tree.introspection import frames_as_yaml
        return frames_as_yaml(self.frame_infos(), current_time_ns)

    def to_dot(self, current_time_ns: int = 0) -> str:
        """Return a Graphviz ``digraph`` of the tree with the same facts on the edges."""
        from kin_ros.tree.introspection import frames_as_dot
        return frames_as_dot(self.frame_infos(), current_time_ns)

    def __len__(self) -> int:
        """Return the number of known frames."""
        with self._lock:
            return len(set(self._caches) | set(self._parent_refs))

    def __repr__(self) -> str:
        return (f'TransformBuffer(cache_time_ns={self.cache_time_ns}, '
                f'frames={len(self)})')
