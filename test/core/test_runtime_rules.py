"""How executables start: command-line splitting, one-line errors, one home for rclpy internals.

Pure (rclpy blocked): ``kin_ros.arguments`` and a scan of the source tree.
"""

import ast
from pathlib import Path

import pytest

from kin_ros.arguments import EXIT_USAGE, ArgumentParser, split_ros_args

PACKAGE = Path(__file__).resolve().parents[2] / 'kin_ros'


@pytest.mark.parametrize('argv, own, ros', [
    ([], [], []),
    (['bag', '--rate', '2'], ['bag', '--rate', '2'], []),
    (['bag', '--ros-args', '-p', 'rate:=2.0'], ['bag'], ['--ros-args', '-p', 'rate:=2.0']),
    # A program's own FROM:=TO stays its own (rcl would read it as a ROS 1 remap rule).
    (['bag', '--remap', '/a:=/b', '--ros-args', '-r', '__ns:=/x', '--', '--loop'],
     ['bag', '--remap', '/a:=/b', '--loop'], ['--ros-args', '-r', '__ns:=/x', '--']),
    (['--ros-args', '-p', 'a:=1', '--', 'x', '--ros-args', '-p', 'b:=2'],
     ['x'], ['--ros-args', '-p', 'a:=1', '--', '--ros-args', '-p', 'b:=2']),
    (['--', '--ros-args'], ['--'], ['--ros-args']),
])
def test_split_ros_args_keeps_the_ros_blocks_whole(argv, own, ros):
    assert split_ros_args(argv) == (own, ros)


def test_argument_errors_are_one_line_with_exit_status_2(capsys):
    parser = ArgumentParser(prog='tool')
    parser.add_argument('--rate', type=float)
    sub = parser.add_subparsers(dest='verb', required=True)
    sub.add_parser('play').add_argument('path')
    with pytest.raises(SystemExit) as exc:
        parser.parse_args(['--rate', 'fast', 'play', 'x'])
    assert exc.value.code == EXIT_USAGE
    assert capsys.readouterr().err == ("tool: error: argument --rate: invalid float value: "
                                       "'fast' (see tool --help)\n")
    with pytest.raises(SystemExit) as exc:
        parser.parse_args(['play'])
    assert exc.value.code == EXIT_USAGE
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and err.startswith('tool play: error: ') and 'path' in err


def _sources():
    for path in sorted(PACKAGE.rglob('*.py')):
        yield path.relative_to(PACKAGE.parent).as_posix(), path.read_text()


#: rclpy and rosidl below their public API; only kin_ros/ros/rclpy_internals.py may use them.
INTERNALS = ('take_message', '_executor', '_rclpy', 'rclpy_implementation', '_rclpy_pybind11',
             'handle', 'publish_raw', '_check_fields', '_time_source', '_descriptors',
             'can_execute', 'CallbackGroup')


def test_rclpy_internals_are_used_in_one_module_only():
    users = {}
    for name, text in _sources():
        tree = ast.parse(text)
        found = {node.attr for node in ast.walk(tree) if isinstance(node, ast.Attribute)
                 and node.attr in INTERNALS}
        found |= {node.value for node in ast.walk(tree) if isinstance(node, ast.Constant)
                  and node.value in INTERNALS}
        found |= {alias.name for node in ast.walk(tree)
                  if isinstance(node, (ast.Import, ast.ImportFrom))
                  for alias in node.names if alias.name.split('.')[-1] in INTERNALS}
        found |= {node.module for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)
                  and node.module and any(p in INTERNALS for p in node.module.split('.'))}
        if found:
            users[name] = sorted(found)
    assert set(users) == {'kin_ros/ros/rclpy_internals.py'}, users


def test_executables_start_through_the_runtime():
    """No node module initialises, spins or shuts rclpy down itself (the runtime does)."""
    by_hand = {}
    for name, text in _sources():
        if not name.startswith('kin_ros/nodes/') or name == 'kin_ros/nodes/runtime.py':
            continue
        calls = {f'{node.func.value.id}.{node.func.attr}' for node in ast.walk(ast.parse(text))
                 if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                 and isinstance(node.func.value, ast.Name) and node.func.value.id == 'rclpy'}
        calls &= {'rclpy.init', 'rclpy.spin', 'rclpy.spin_once', 'rclpy.shutdown',
                  'rclpy.try_shutdown'}
        if calls:
            by_hand[name] = sorted(calls)
    assert by_hand == {}


def test_every_main_takes_the_same_form():
    """``def main(args: Sequence[str] | None = None) -> int`` in every node module."""
    forms = {}
    for name, text in _sources():
        if not name.startswith('kin_ros/nodes/'):
            continue
        for node in ast.parse(text).body:
            if isinstance(node, ast.FunctionDef) and node.name == 'main':
                forms[name] = (ast.unparse(node.args), ast.unparse(node.returns))
    assert len(forms) == 13
    assert set(forms.values()) == {('args: Sequence[str] | None=None', 'int')}, forms
