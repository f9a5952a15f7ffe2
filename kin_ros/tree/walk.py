"""The buffer's one walk to the lowest common frame (tf2's ``BufferCore::walkToTopParent``).

:data:`TEMPLATE` is the walk, written once: from the source towards the root, calling a
*gatherer* on each link's cache, then from the target until it meets a frame of the source's
path. An :class:`Accumulator` fills in what is gathered per link, what is kept while walking,
the answer when the walk meets (or when the target lies on the source's path) and what a
failure does. :func:`build` turns the template and one accumulator into a plain method of
:class:`~kin_ros.tree.buffer.TransformBuffer`, once, at import: each query then runs a walk
with its accumulator written into the loop, without a call or a branch per link to choose it
(the walk is the hot path of every lookup; an indirect call per link made it 5 to 20 %
slower than a hand-written walk per query).

A built walk is ``walk(self, target, source, t, fn) -> answer``: ``self`` the buffer (its
``_caches`` and error builders), ``target`` and ``source`` two different frame ids, ``t`` the
time in ns (0 for an all-static path), ``fn`` the tf2 function name its errors cite.
"""

from collections.abc import Callable
from dataclasses import dataclass
import linecache
import textwrap

from kin_ros.tree.pose_tuple import compose, inverse_compose, tf2_sign

#: Longest walk from a frame to its root before the tree is declared to contain a loop.
MAX_GRAPH_DEPTH = 1000

#: The walk. ``{name}`` marks where an accumulator's code goes (indented as the mark). Calls
#: are written as CPython specialises them best: ``caches.get(frame)`` and ``chain.append(x)``
#: on the object, not through a bound-method alias (``get = caches.get``), which costs more
#: per call than it saves.
TEMPLATE = """\
def {name}(self, target, source, t, fn):
    caches = self._caches
    {up_init}
    index = {{source: {mark0}}}  # the frames of the source's path, with the walk's mark
    miss = None  # a link of the source's path without data at t
    frame = source
    while frame != target:
        c = caches.get(frame)
        if c is None:
            break
        item = {gather}
        if item is None:
            miss = c
            break
        {up_step}
        frame = item[0]
        if frame in index:
            {fail_loop}
        index[frame] = {mark}
    else:
        {up_done}
    {down_init}
    depth = 0
    frame = target
    while frame not in index:
        c = caches.get(frame)
        if c is None:
            {fail_root}
        item = {gather}
        if item is None:
            {fail_data}
        {down_step}
        frame = item[0]
        depth += 1
        if depth > MAX_GRAPH_DEPTH:
            {fail_loop}
    {done}
"""

#: Failures raising tf2's errors (:meth:`TransformBuffer._walk_error`): an unknown frame
#: first, then the link without data (the source's, if the target cannot reach its path),
#: else no common frame.
RAISE = {
    'fail_root': 'raise self._walk_error(fn, target, source, t, miss)',
    'fail_data': 'raise self._walk_error(fn, target, source, t, c)',
    'fail_loop': 'raise self._walk_error(fn, target, source, t, None, True)',
}
#: Failures returning ``False`` (a check that must not pay for an error message).
QUIET = dict.fromkeys(RAISE, 'return False')


@dataclass(frozen=True)
class Accumulator:
    """What one query gathers and keeps on the walk: code filled into :data:`TEMPLATE`.

    ``gather``: an expression of the link's cache ``c`` (and ``t``) giving a tuple whose first
    item is the link's parent, or None where the link has no data at ``t``; the statements
    ``up_init``/``up_step`` (source side, ``item`` in hand) and ``down_init``/``down_step``
    (target side); ``mark0``/``mark``: what ``index`` keeps per frame of the source's path;
    ``up_done``: the answer when the target is on the source's path; ``done``: the answer
    when the target's walk meets that path at ``frame``; ``fail``: :data:`RAISE` or
    :data:`QUIET`.
    """

    name: str
    gather: str
    up_done: str
    done: str
    up_init: str = 'pass'
    up_step: str = 'pass'
    mark0: str = '0'
    mark: str = '0'
    down_init: str = 'pass'
    down_step: str = 'pass'
    fail: dict | None = None


def _compose_first(chain: list, k: int) -> tuple:
    """Compose ``chain[k-1] * ... * chain[0]`` (``T_common_source``; identity for k == 0)."""
    if k == 0:
        return (1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    acc = chain[0]
    for i in range(1, k):
        acc = compose(chain[i], acc)
    return acc


def _substitute(template: str, fields: dict[str, str]) -> str:
    """Put each field's code where ``{field}`` stands, every line at the mark's indentation."""
    out = []
    for line in template.splitlines():
        stripped = line.strip()
        key = stripped[1:-1] if stripped[:1] == '{' and stripped[-1:] == '}' else None
        if key in fields:
            pad = line[:len(line) - len(line.lstrip())]
            out.extend(pad + code for code in textwrap.dedent(fields[key]).splitlines())
        else:
            out.append(line.format(**fields))
    return '\n'.join(out) + '\n'


def build(acc: Accumulator) -> Callable:
    """Return the walk of :data:`TEMPLATE` with ``acc`` written in, as a plain function."""
    fields = {k: v for k, v in vars(acc).items() if k != 'fail'}
    fields.update(acc.fail if acc.fail is not None else RAISE)
    source = _substitute(TEMPLATE, fields)
    filename = f'<kin_ros.tree.walk {acc.name}>'
    # Tracebacks and debuggers show the generated lines.
    linecache.cache[filename] = (len(source), None, source.splitlines(True), filename)
    scope = {
        'MAX_GRAPH_DEPTH': MAX_GRAPH_DEPTH, 'compose': compose,
        'inverse_compose': inverse_compose, 'tf2_sign': tf2_sign,
        '_compose_first': _compose_first,
    }
    exec(compile(source, filename, 'exec'), scope)
    walk = scope[acc.name]
    walk.__doc__ = f'The one walk with the {acc.name!r} accumulator (kin_ros.tree.walk).'
    walk.__module__ = __name__
    walk.source = source
    return walk


#: ``T_target_source`` at ``t`` with tf2's sign: interpolated links, composed as they come
#: on the target's side, kept to compose the first ``k`` on the source's.
POSE = Accumulator(
    name='walk_pose',
    gather='c.at(t)',
    up_init='chain = []',
    up_step='chain.append(item[1])',
    mark='len(chain)',
    up_done='return tf2_sign(_compose_first(chain, len(chain)))',
    down_init='tgt = None',
    down_step='tgt = item[1] if tgt is None else compose(item[1], tgt)',
    done="""\
        src = _compose_first(chain, index[frame])
        return tf2_sign(src if tgt is None else inverse_compose(tgt, src))""",
)

#: The latest common time: the oldest of the newest stamps of the dynamic links (0: none);
#: ``index`` keeps the oldest so far on the source's side.
_KEEP_OLDEST = """\
    s = item[1]
    if s is not None and ({m} is None or s < {m}):
        {m} = s"""
LATEST = Accumulator(
    name='walk_latest',
    gather='c.link',
    up_init='m = None',
    up_step=_KEEP_OLDEST.format(m='m'),
    mark0='None',
    mark='m',
    up_done='return m or 0',
    down_init='m2 = None',
    down_step=_KEEP_OLDEST.format(m='m2'),
    done="""\
        m = index[frame]
        if m is None:
            return m2 or 0
        return m if m2 is None or m < m2 else m2""",
)
#: The same, None instead of an error (a check's time 0).
LATEST_OR_NONE = Accumulator(**{**vars(LATEST), 'name': 'walk_latest_or_none',
                                'fail': dict.fromkeys(RAISE, 'return None')})

#: ``can_transform``: every link has data at ``t`` (its stored sample, no math); True/False.
PATH = Accumulator(
    name='walk_path',
    gather='c.sample_at(t)',
    up_done='return True',
    done='return True',
    fail=QUIET,
)

#: The vectorised lookup: the caches of the path by the newest parents, ``(up, down)``.
CACHES = Accumulator(
    name='walk_caches',
    gather='(c.link[0], c)',
    up_init='up = []',
    up_step='up.append(c)',
    mark='len(up)',
    up_done='return up, []',
    down_init='down = []',
    down_step='down.append(c)',
    done='return up[:index[frame]], down',
)
