"""The one walk's template (kin_ros.tree.walk): accumulators written into it, its failures."""

import inspect

import pytest

from kin_ros.tree import (
    ConnectivityException,
    ForwardExtrapolationException,
    LookupException,
    TransformBuffer,
)
from kin_ros.tree.walk import QUIET, Accumulator, build

S = 10**9

#: A new query in a few lines: the frames of the path, ``(source side, target side, common)``.
FRAMES = Accumulator(
    name='walk_frames',
    gather='c.at(t)',
    up_init='up = [source]',
    up_step='up.append(item[0])',
    mark='len(up) - 1',
    up_done='return up, [], target',
    down_init='down = [target]',
    down_step='down.append(item[0])',
    done='return up[:index[frame] + 1], down, frame',
)


@pytest.fixture
def robots():
    """Three robots in seven frames: A -> B -> C, A -> D -> E (dynamic), A -> F -> G (static)."""
    buf = TransformBuffer()
    for parent, child in (('A', 'B'), ('B', 'C'), ('A', 'D'), ('D', 'E')):
        for k in (1, 2):
            assert buf.set_transform_tuple((1.0, 0, 0, 0, k, 0, 0), parent, child, k * S)
    for parent, child in (('A', 'F'), ('F', 'G')):
        assert buf.set_transform_tuple((1.0, 0, 0, 0, 1, 0, 0), parent, child, 0, static=True)
    return buf


def test_an_accumulator_of_ones_own_walks_the_path_to_the_lowest_common_frame(robots):
    walk = build(FRAMES)
    assert walk(robots, 'E', 'C', S, 'x') == (['C', 'B', 'A'], ['E', 'D', 'A'], 'A')
    assert walk(robots, 'A', 'C', S, 'x') == (['C', 'B', 'A'], [], 'A')  # target on the path
    assert walk(robots, 'C', 'A', S, 'x') == (['A'], ['C', 'B', 'A'], 'A')
    assert walk(robots, 'B', 'C', S, 'x') == (['C', 'B'], [], 'B')
    assert walk(robots, 'G', 'E', S, 'x') == (['E', 'D', 'A'], ['G', 'F', 'A'], 'A')


def test_a_built_walk_raises_tf2s_errors_or_answers_false(robots):
    walk = build(FRAMES)
    with pytest.raises(ForwardExtrapolationException, match='from frame \\[C\\] to frame '
                       '\\[E\\]'):
        walk(robots, 'E', 'C', 3 * S, 'lookupTransform')
    with pytest.raises(LookupException, match='"Z" passed to someQuery argument target_frame'):
        walk(robots, 'Z', 'C', S, 'someQuery')
    robots.set_transform_tuple((1.0, 0, 0, 0, 0, 0, 0), 'X', 'Y', 0, static=True)
    with pytest.raises(ConnectivityException):
        walk(robots, 'Y', 'C', S, 'lookupTransform')
    quiet = build(Accumulator(**{**vars(FRAMES), 'name': 'walk_frames_quiet', 'fail': QUIET}))
    assert quiet(robots, 'E', 'C', 3 * S, 'x') is False
    assert quiet(robots, 'Y', 'C', S, 'x') is False
    assert quiet(robots, 'Z', 'C', S, 'x') is False
    assert quiet(robots, 'G', 'E', S, 'x')[2] == 'A'


def test_each_query_runs_the_template_with_its_gatherer_in_the_loop():
    # The accumulator is written into the walk, not called per link: one gatherer expression,
    # on both sides, and the source a debugger or traceback shows is the generated one.
    for walk, gather in ((TransformBuffer._walk_pose, 'c.at(t)'),
                         (TransformBuffer._walk_latest, 'c.link'),
                         (TransformBuffer._walk_latest_or_none, 'c.link'),
                         (TransformBuffer._walk_path, 'c.sample_at(t)'),
                         (TransformBuffer._walk_caches, '(c.link[0], c)')):
        source = inspect.getsource(walk)
        assert source == walk.source
        assert source.count(f'item = {gather}\n') == 2, source
        assert '{' not in source.replace('{source:', '')  # every field filled in
