"""view_frames' outputs: the buffer's writers; hostile or huge trees escaped, quoted, drawn."""

from __future__ import annotations

import re

import yaml

from kin_ros.geometry import Transform
from kin_ros.ros import Buffer
from kin_ros.ros.conversions import to_transform_stamped
from kin_ros.tree.drawing import _layout, render_tree_png
from kin_ros.tree.frame_graph import EdgeStats, FrameGraphRecorder, frames_dot, frames_yaml

CRAFTED = ['a"b', 'back\\', 'two\nlines', 'x" -> "evil', "q'uote: [1]"]


def test_crafted_frame_ids_are_escaped_in_dot_and_quoted_in_yaml():
    edges = [EdgeStats('map', child, f'node "{i}"\\', False, count=2, oldest_ns=0,
                       newest_ns=10**9) for i, child in enumerate(CRAFTED)]
    dot = frames_dot(edges, now_ns=5 * 10**9)
    # One line per edge (the legend's arrow to the root, as tf2's, aside).
    lines = [line for line in dot.split('\n') if ' -> ' in line and 'legend' not in line]
    assert len(lines) == len(CRAFTED), dot
    for line in lines:
        # Escapes removed, the line is exactly "map" -> "<child>"[label="..."]: one edge.
        unescaped = re.sub(r'\\(.)', '', line)
        assert unescaped.count('"') == 6, line
        assert line.startswith('"map" -> "') and line.endswith('\\n"];'), line
    assert yaml.safe_load(frames_yaml(edges)).keys() == set(CRAFTED)


def test_a_1500_frame_chain_is_laid_out_and_drawn(tmp_path):
    edges = [EdgeStats(f'f{i}', f'f{i + 1}', 'b', True) for i in range(1500)]
    pos = _layout(edges)
    assert pos['f0'] == (0.0, 0.0) and pos['f1500'] == (0.0, 1500.0) and len(pos) == 1501
    out = render_tree_png(edges, tmp_path / 'chain.png')
    assert out.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    # A loop is placed once, not followed forever.
    loop = [EdgeStats('a', 'b', 'x', True), EdgeStats('b', 'a', 'x', True)]
    assert set(_layout(loop)) == {'a', 'b'}
    # The layout of a small tree: leaves spread, parents centred over their children.
    tree = [EdgeStats('map', 'odom', 'x', True), EdgeStats('odom', 'base', 'x', True),
            EdgeStats('odom', 'laser', 'x', True), EdgeStats('map', 'b2', 'x', True)]
    assert _layout(tree) == {'b2': (0.0, 1.0), 'base': (1.0, 2.0), 'laser': (2.0, 2.0),
                             'odom': (1.5, 1.0), 'map': (0.75, 0.0)}


def test_the_recorded_graph_is_written_as_the_buffer_writes_its_frames():
    # One writer, one rate rule: the same messages into a Buffer and into the recorder give
    # the buffer's allFramesAsYAML text (tf2's n / max(span, 100 us)), plus the static key.
    buffer, recorder = Buffer(), FrameGraphRecorder()
    messages = [(to_transform_stamped(Transform(), 'odom', 'base_link', k * 20_000_000),
                 '/sim', False) for k in range(51)]            # 51 stamps over 1 s: 51 Hz
    messages += [(to_transform_stamped(Transform(), 'map', 'odom', 3 * 10**9), '/loc', False),
                 (to_transform_stamped(Transform(), 'base_link', 'laser', 5), '/tsp', True)]
    for msg, authority, static in messages:
        buffer.insert_transform(msg, authority, static)
        recorder.add(msg, authority, static, 10**10)
    text = frames_yaml(recorder.edges())
    assert [line for line in text.split('\n') if 'static:' not in line] == \
        buffer.all_frames_as_yaml().split('\n')
    doc = yaml.safe_load(text)
    assert doc['base_link']['rate'] == 51.0 and doc['odom']['rate'] == 10000.0
    assert doc['laser'] == {'parent': 'base_link', 'broadcaster': '/tsp', 'rate': 10000.0,
                            'most_recent_transform': 0.0, 'oldest_transform': 0.0,
                            'buffer_length': 0.0, 'static': True}
    assert doc['base_link']['static'] is False
    assert frames_dot(recorder.edges(), 10**10) == buffer.core.to_dot(10**10)
