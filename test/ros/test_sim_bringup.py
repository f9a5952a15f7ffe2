"""bringup: two namespaced robots, static transforms and pattern drivers in one process."""

import math
import textwrap

from nav_msgs.msg import Odometry, Path
import pytest
import rclpy
from test_sim_diff_drive import pose_of, twist_of
from visualization_msgs.msg import MarkerArray

from kin_ros.models import Ackermann
from kin_ros.nodes.bringup import create_nodes, load_config
from kin_ros.paths import config_path

from conftest import wait_for
from procs import executable

BRINGUP = textwrap.dedent("""
    nodes:
      - type: diff_drive_sim
        name: sim
        namespace: robot1
        parameters:
          wheel_radius: 0.05
          wheel_separation: 0.15
          publish_path: true
          path_length: 20
          initial_pose: [1, 0, 0]
      - type: ackermann_sim
        name: sim
        namespace: car1
        parameters: {wheelbase: 0.5, track_width: 0.3, publish_markers: true}
      - type: static_transform_publisher
        name: world_frames
        transforms:
          - {parent: world, child: robot1/odom, translation: [0, 2, 0]}
          - {parent: world, child: car1/odom, translation: [0, -2, 0],
             rotation_rpy: [0, 0, 1.5707963267948966]}
      - type: drive_pattern
        name: driver
        namespace: robot1
        parameters: {pattern: circle, speed: 0.2, size: 0.5, repeat: 0}
      - type: drive_pattern
        name: driver
        namespace: car1
        parameters:
          pattern: segments
          segments: [[0.3, 0.0, 0.3], [0.3, 0.3, 1000]]
""")


def test_two_robots_static_transforms_patterns_path_markers(spawn, probe, tmp_path):
    robot = probe.collect(Odometry, '/robot1/odom')
    car = probe.collect(Odometry, '/car1/odom')
    path = probe.collect(Path, '/robot1/path')
    markers = probe.collect(MarkerArray, '/car1/markers')
    tfs = probe.collect_transforms('/tf')
    config = tmp_path / 'bringup.yaml'
    config.write_text(BRINGUP)
    proc = spawn([executable('bringup'), str(config)])
    # Both robots are driven by their pattern nodes: (v, v / radius) and the segment list.
    assert wait_for(lambda: robot and abs(twist_of(robot[-1])[1] - 0.4) < 1e-9
                    and car and abs(twist_of(car[-1])[1] - 0.3) < 1e-9, timeout=40), \
        spawn.output(proc)
    assert abs(twist_of(robot[-1])[0] - 0.2) < 1e-12 and abs(twist_of(car[-1])[0] - 0.3) < 1e-12
    assert (robot[-1].header.frame_id, robot[-1].child_frame_id) == ('robot1/odom',
                                                                     'robot1/base_link')
    assert (car[-1].header.frame_id, car[-1].child_frame_id) == ('car1/odom', 'car1/base_link')
    # Started at initial_pose [1, 0, 0] (YAML ints), robot1 circles the centre (1, 0.5).
    for m in list(robot):
        x, y, _ = pose_of(m)
        assert math.hypot(x - 1.0, y - 0.5) == pytest.approx(0.5, abs=1e-9)
    # Both transforms share /tf, told apart by their prefixed frames.
    assert wait_for(lambda: {t.child_frame_id for t in list(tfs)}
                    >= {'robot1/base_link', 'car1/base_link'}, timeout=20)
    # Static transforms are latched: a subscriber joining now still receives them.
    statics = probe.collect_transforms('/tf_static', latched=True)
    assert wait_for(lambda: len(statics) >= 2, timeout=20)
    by_child = {t.child_frame_id: t for t in statics}
    assert by_child['robot1/odom'].header.frame_id == 'world'
    assert by_child['robot1/odom'].transform.translation.y == 2.0
    q = by_child['car1/odom'].transform.rotation
    assert 2 * math.atan2(q.z, q.w) == pytest.approx(math.pi / 2, abs=1e-12)
    # The path trail: at most path_length poses in the odometry frame, oldest first.
    assert wait_for(lambda: path and len(path[-1].poses) == 20, timeout=30)
    trail = path[-1]
    assert trail.header.frame_id == 'robot1/odom'
    assert all(p.header.frame_id == 'robot1/odom' for p in trail.poses)
    stamps = [p.header.stamp.sec * 10 ** 9 + p.header.stamp.nanosec for p in trail.poses]
    assert stamps == sorted(stamps) and len(set(stamps)) == 20
    # Markers: footprint, wheels, and the front wheels at the Ackermann angles of phi.
    phi = math.atan(0.3 * 0.5 / 0.3)  # within the default 0.5 rad limit
    expect = Ackermann(0.5, 0.5, 0.3).front_wheel_angles(phi)

    def steered_wheels(arr) -> list:
        return sorted((m for m in arr if m.ns == 'steered_wheels'), key=lambda m: m.id)

    def steered_yaws(arr) -> list[float]:
        return [2 * math.atan2(m.pose.orientation.z, m.pose.orientation.w)
                for m in steered_wheels(arr)]
    # A markers message of a step that steers phi (a command late under load times out, and
    # the car stops and straightens its wheels until the next one).
    assert wait_for(lambda: markers and steered_yaws(markers[-1].markers) == [
        pytest.approx(expect.left, abs=1e-9), pytest.approx(expect.right, abs=1e-9)],
        timeout=20), [steered_yaws(m.markers) for m in list(markers)[-5:]]
    arr = markers[-1].markers
    assert {m.ns for m in arr} == {'footprint', 'wheels', 'steered_wheels'}
    assert all(m.header.frame_id == 'car1/base_link' for m in arr)
    steered = steered_wheels(arr)
    assert steered[0].pose.position.x == 0.5 and steered[0].pose.position.y == 0.15
    assert spawn.stop(proc) == 0, spawn.output(proc)
    assert 'Traceback' not in spawn.output(proc)
    assert 'never retrieved' not in spawn.output(proc)


def test_shipped_two_robot_config_creates_its_nodes():
    config = load_config('two_robots.yaml')
    assert config_path('two_robots.yaml').exists()
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        nodes = create_nodes(config.nodes, context=context)
        try:
            names = sorted(n.get_fully_qualified_name() for n in nodes)
            assert names == ['/car1/driver', '/car1/sim', '/robot1/driver', '/robot1/sim',
                             '/world_frames']
            sim = next(n for n in nodes if n.get_fully_qualified_name() == '/robot1/sim')
            assert sim.config.odom_frame == 'robot1/odom'
            assert sim.model.wheel_radius == 0.05 and sim.model.wheel_separation == 0.15
            assert sim.config.motion.linear.max_velocity == 0.5
            static = next(n for n in nodes if n.get_name() == 'world_frames')
            assert {(s.parent, s.child) for s in static.specs} == {
                ('world', 'robot1/odom'), ('world', 'car1/odom'),
                ('robot1/base_link', 'robot1/camera')}
        finally:
            for n in nodes:
                n.destroy_node()
        # Entries without a name get the type's default name.
        nodes = create_nodes(load_config({'nodes': [
            {'type': 'diff_drive_sim'}, {'type': 'ackermann_sim'}, {'type': 'drive_pattern'},
            {'type': 'static_transform_publisher',
             'transforms': [{'parent': 'a', 'child': 'b', 'rotation_xyzw': [0, 0, 1, 1]}]},
        ]}).nodes, context=context)
        try:
            assert [n.get_name() for n in nodes] == ['diff_drive_sim', 'ackermann_sim',
                                                    'drive_pattern',
                                                    'static_transform_publisher']
            q = nodes[3].specs[0].transform.rotation
            assert (q.z, q.w) == (pytest.approx(math.sqrt(0.5)), pytest.approx(math.sqrt(0.5)))
        finally:
            for n in nodes:
                n.destroy_node()
        # Typos and bad values name the entry.
        with pytest.raises(ValueError, match=r'nodes\[0\].*unknown parameters.*wheel_radus'):
            create_nodes(load_config({'nodes': [{'type': 'diff_drive_sim',
                                                 'parameters': {'wheel_radus': 0.1}}]}).nodes,
                         context=context)
        with pytest.raises(ValueError, match=r'nodes\[0\]'):
            create_nodes(load_config({'nodes': [{'type': 'ackermann_sim',
                                                 'parameters': {'wheelbase': -1.0}}]}).nodes,
                         context=context)
    finally:
        rclpy.try_shutdown(context=context)
    with pytest.raises(ValueError, match='type must be one of'):
        load_config({'nodes': [{'type': 'rviz2'}]})
    with pytest.raises(ValueError, match='unknown keys'):
        load_config({'nodes': [{'type': 'drive_pattern', 'params': {}}]})
    with pytest.raises(ValueError, match='no such file'):
        load_config('does_not_exist.yaml')
