"""tf2_msgs as `make setup` builds it (interfaces/tf2_msgs): Jazzy's definitions and type hashes.

The hash of ``tf2_msgs/msg/TFMessage`` is the one a real Jazzy node (robot_state_publisher,
tf2_ros) announces over DDS, so kin_ros and tf2_ros match each other's ``/tf`` endpoints.
"""

import json
import os
from pathlib import Path
import subprocess
import sys

from ament_index_python.packages import get_package_share_directory
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import TransformStamped
import pytest
import rclpy
from tf2_msgs.action import LookupTransform
from tf2_msgs.msg import TF2Error, TFMessage
from tf2_msgs.srv import FrameGraph

REPO = Path(__file__).resolve().parents[2]
BUILD = REPO / 'interfaces' / 'build.sh'
JAZZY_TFMESSAGE_HASH = 'RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087'


def test_tfmessage_type_hash_on_the_wire_is_jazzys():
    """The hash the publisher announces in discovery, as `ros2 topic info -v` shows it."""
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node('tf2_msgs_hash', context=context)
        node.create_publisher(TFMessage, '/tf2_msgs_hash_check', 1)
        infos = node.get_publishers_info_by_topic('/tf2_msgs_hash_check')
        assert [i.topic_type for i in infos] == ['tf2_msgs/msg/TFMessage']
        assert str(infos[0].topic_type_hash) == JAZZY_TFMESSAGE_HASH
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


def test_installed_type_description_has_jazzys_hash():
    share = Path(get_package_share_directory('tf2_msgs'))
    description = json.loads((share / 'msg' / 'TFMessage.json').read_text())
    hashes = {h['type_name']: h['hash_string'] for h in description['type_hashes']}
    assert hashes['tf2_msgs/msg/TFMessage'] == JAZZY_TFMESSAGE_HASH


def test_definitions_are_jazzys():
    assert TFMessage.get_fields_and_field_types() == {
        'transforms': 'sequence<geometry_msgs/TransformStamped>'}
    msg = TFMessage(transforms=[TransformStamped(child_frame_id='a'),
                                TransformStamped(child_frame_id='b')])
    assert [t.child_frame_id for t in msg.transforms] == ['a', 'b']
    assert (TF2Error.NO_ERROR, TF2Error.LOOKUP_ERROR, TF2Error.CONNECTIVITY_ERROR,
            TF2Error.EXTRAPOLATION_ERROR, TF2Error.INVALID_ARGUMENT_ERROR,
            TF2Error.TIMEOUT_ERROR, TF2Error.TRANSFORM_ERROR) == (0, 1, 2, 3, 4, 5, 6)
    assert TF2Error.get_fields_and_field_types() == {'error': 'uint8', 'error_string': 'string'}
    assert FrameGraph.Request.get_fields_and_field_types() == {}
    assert FrameGraph.Response.get_fields_and_field_types() == {'frame_yaml': 'string'}
    assert LookupTransform.Goal.get_fields_and_field_types() == {
        'target_frame': 'string', 'source_frame': 'string',
        'source_time': 'builtin_interfaces/Time', 'timeout': 'builtin_interfaces/Duration',
        'target_time': 'builtin_interfaces/Time', 'fixed_frame': 'string',
        'advanced': 'boolean'}
    assert LookupTransform.Result.get_fields_and_field_types() == {
        'transform': 'geometry_msgs/TransformStamped', 'error': 'tf2_msgs/TF2Error'}
    assert LookupTransform.Feedback.get_fields_and_field_types() == {}
    goal = LookupTransform.Goal(source_time=Time(sec=3), timeout=Duration(nanosec=5))
    assert (goal.source_time.sec, goal.timeout.nanosec) == (3, 5)


def test_colcon_never_builds_a_second_tf2_msgs():
    assert (REPO / 'interfaces' / 'tf2_msgs' / 'COLCON_IGNORE').is_file()


def _run_build(tmp_path: Path, tools: dict[str, str]) -> subprocess.CompletedProcess:
    """Run interfaces/build.sh on a venv without tf2_msgs and a PATH holding only ``tools``.

    ``tools`` maps a command name to a shell script body, or to '' for a link to the real one.
    """
    venv = tmp_path / 'venv'
    (venv / 'bin').mkdir(parents=True)
    # -S: no site-packages, so `import tf2_msgs.msg` fails as in a fresh pip-only venv.
    python = venv / 'bin' / 'python'
    python.write_text(f'#!/bin/sh\nexec {sys.executable} -S "$@"\n')
    python.chmod(0o755)
    bin_dir = tmp_path / 'bin'
    bin_dir.mkdir()
    for name, body in tools.items():
        path = bin_dir / name
        if body:
            path.write_text('#!/bin/sh\n' + body + '\n')
            path.chmod(0o755)
        else:
            real = subprocess.run(['bash', '-c', f'command -v {name}'], capture_output=True,
                                  text=True, check=True).stdout.strip()
            path.symlink_to(real)
    env = {'PATH': str(bin_dir), 'HOME': os.environ.get('HOME', '/tmp')}
    return subprocess.run(['/bin/bash', str(BUILD), str(venv)], env=env, capture_output=True,
                          text=True, timeout=60)


BASIC = {'dirname': '', 'sed': '', 'sort': '', 'head': ''}


@pytest.mark.parametrize('tools, says', [
    (BASIC, 'needs cmake >= 3.21: install it'),
    (BASIC | {'cmake': 'echo cmake version 3.16.3'}, 'needs cmake >= 3.21, found 3.16.3'),
    (BASIC | {'cmake': 'echo cmake version 3.28.3'}, 'needs a C and C++ compiler'),
], ids=['no-cmake', 'old-cmake', 'no-compiler'])
def test_missing_build_tool_is_one_line_saying_what_to_install(tmp_path, tools, says):
    out = _run_build(tmp_path, tools)
    assert out.returncode == 1, out.stdout + out.stderr
    assert out.stdout == ''
    lines = out.stderr.splitlines()
    assert len(lines) == 1, out.stderr
    assert lines[0].startswith('make setup: building tf2_msgs ' + says), lines[0]
    assert 'install' in lines[0]
