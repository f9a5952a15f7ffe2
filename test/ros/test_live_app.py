"""Foxglove Studio 1.48 in headless Chromium against foxglove_bridge, and on a recording.

What a person would see, read from the app's DOM: the connection in the Data source sidebar,
the topics and their types, the layout's panel titles, robot1's pose in the Raw Messages panel
(compared with the odometry the simulator published), the frame tree in the 3D panel's
settings, and no player problem in the console. Then a recording made here with mcap_record
opened with Studio's "Open local file", at a point in its middle.

The app, React and playwright come from ``make setup-browser`` (``test/browser``); without
Chromium or the app the tests skip and say what is missing.
"""

import json
from pathlib import Path
import re
import sys

from geometry_msgs.msg import Twist
from mcap.reader import make_reader
from nav_msgs.msg import Odometry
import pytest
from test_foxglove_bridge import free_port, start_bridge

from conftest import wait_for
from procs import executable

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'browser'))
import studio  # noqa: E402

MISSING = studio.missing()
pytestmark = pytest.mark.skipif(MISSING is not None, reason=MISSING or '')

ODOM_TOPIC = '/robot1/odom'
LAYOUT = studio.DEFAULT_LAYOUT
TITLES = ('World (3D): robot1 and car1', 'Speed (m/s)', 'Yaw rate (rad/s)')
#: The frame tree of one diff-drive robot under the static world -> robot1/odom, as the 3D
#: panel's settings list it (two spaces a level).
FRAME_TREE = 'world\n  robot1/odom\n    robot1/base_link'


@pytest.fixture(scope='module')
def browser(tmp_path_factory):
    """Headless Chromium with a fresh profile, for the module."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        context = studio.launch_chromium(playwright, tmp_path_factory.mktemp('chromium'))
        yield context
        context.close()


@pytest.fixture(scope='module')
def app(tmp_path_factory):
    """Serve the Studio app on 127.0.0.1 with config/foxglove_layout.json preloaded.

    ``?layout=/files/plots.json`` seeds the same layout without its 3D and Raw Messages panels.
    """
    layout = json.loads(LAYOUT.read_text())
    layout['configById'] = {k: v for k, v in layout['configById'].items()
                            if k.startswith('Plot!')}
    layout['layout'] = {'direction': 'column', 'first': 'Plot!kin_ros_speed',
                        'second': 'Plot!kin_ros_yaw_rate'}
    plots = tmp_path_factory.mktemp('layouts') / 'plots.json'
    plots.write_text(json.dumps(layout))
    with studio.StudioServer(files={'plots.json': plots}) as server:
        yield server


@pytest.fixture
def page(browser, app):
    """Open a new page of the app for the test; close it after."""
    studio_page = studio.StudioPage(browser.new_page(), app.url)
    yield studio_page
    studio_page.page.close()


def start_robot(spawn, probe):
    """Start static world -> robot1/odom, diff_drive_sim in /robot1, cmd_vel 0.2 m/s 0.5 rad/s."""
    spawn([executable('static_transform_publisher'), '--x', '1.0', '--y', '2.0',
           '--frame-id', 'world', '--child-frame-id', 'robot1/odom'], name='static_world')
    sim = spawn([executable('diff_drive_sim'), '--ros-args', '-r', '__ns:=/robot1',
                 '-p', 'publish_path:=true', '-p', 'publish_markers:=true'],
                name='diff_drive_sim')
    cmd_vel = probe.node.create_publisher(Twist, '/robot1/cmd_vel', 10)
    command = Twist()
    command.linear.x, command.angular.z = 0.2, 0.5
    probe.node.create_timer(0.05, lambda: cmd_vel.publish(command))
    return sim


def panel(page: studio.StudioPage, text: str):
    """Return the mosaic window (panel) whose text contains ``text``."""
    return page.page.locator('.mosaic-window', has_text=text).first


def panel_titles(page: studio.StudioPage) -> list[str]:
    """Return the titles in the panels' toolbars."""
    return page.page.locator('[data-testid="mosaic-drag-handle"]').evaluate_all(
        'headers => headers.map(h => h.querySelector(".MuiTypography-root"))'
        '.filter(t => t).map(t => t.textContent.trim())')


def raw_pose(page: studio.StudioPage) -> tuple[float, float] | None:
    """Return (x, y) of the position in Raw Messages (``/robot1/odom.pose.pose``)."""
    raw = panel(page, 'nav_msgs/msg/Odometry @')   # the message's header line
    if not raw.count():
        return None
    text = raw.inner_text().replace('\xa0', ' ')
    match = re.search(r'position.*?\nx\s*\n?\s*(\S+)\s*\ny\s*\n?\s*(\S+)', text, re.S)
    return (float(match[1]), float(match[2])) if match else None


def frame_tree(page: studio.StudioPage) -> str:
    """Open the 3D panel's settings and return the frame tree it lists under Transforms."""
    if not page.page.get_by_text('3D panel settings').count():
        panel(page, TITLES[0]).locator(
            '[data-testid="mosaic-drag-handle"] button').first.click()
        page.wait_for_text('3D panel settings')
    if not page.page.get_by_text('robot1/base_link', exact=True).count():
        page.page.get_by_text('Transforms (', exact=False).first.click()
    text = page.text()
    start = text.find('\nworld\n', text.find('\nTransforms ('))
    end = text.find('\nTopics\n', start)
    return text[start + 1:end] if start >= 0 and end > start else ''


def test_studio_shows_the_live_robot_through_the_bridge(spawn, probe, page):
    direct = probe.collect(Odometry, ODOM_TOPIC)
    start_robot(spawn, probe)
    port = free_port()
    bridge = start_bridge(spawn, port, '--params-file', studio.REPO / 'config' /
                          'foxglove_bridge.yaml')
    assert wait_for(lambda: len(direct) >= 10, timeout=30.0), 'no odometry from the simulator'

    # Connect with the plots only; /tf_static is latched long before any panel needs it.
    page.open(f'ds=foxglove-websocket&ds.url=ws://127.0.0.1:{port}&layout=/files/plots.json')
    # The connection, in the Data source sidebar: its URL and the server's name.
    page.wait_for_text(f'ws://127.0.0.1:{port}')
    page.wait_for_text('kin_ros foxglove_bridge')
    # Studio 1.48 offers only foxglove.websocket.v1; the bridge accepted it.
    assert wait_for(lambda: 'connected (foxglove.websocket.v1)' in spawn.output(bridge),
                    timeout=10.0), spawn.output(bridge)
    # The topics, with their types, in the sidebar's Topics tab (Studio switches to its
    # Problems tab by itself when the player reports one: say which before going back).
    problems_tab = page.page.locator('[role=tab]', has_text='Problems').first
    if problems_tab.get_attribute('aria-selected') == 'true':
        print('Studio showed its Problems tab:', page.text()[:1500])
        page.page.locator('[role=tab]', has_text='Topics').first.click(timeout=30_000)
    for topic, type_name in ((ODOM_TOPIC, 'nav_msgs/msg/Odometry'),
                             ('/tf', 'tf2_msgs/msg/TFMessage'),
                             ('/tf_static', 'tf2_msgs/msg/TFMessage'),
                             ('/robot1/path', 'nav_msgs/msg/Path')):
        listed = f'\n{topic}\n{type_name}\n'
        page.wait_for(lambda listed=listed: listed in page.text(), f'topic {topic}')
    # The speed plot's legend shows the commanded 0.2 m/s.
    page.wait_for(lambda: re.search(r'robot1 speed\s*\n\s*0\.2\s*\n', page.text()),
                  'robot1 speed 0.2 in the plot legend')
    assert panel_titles(page) == list(TITLES[1:])
    # Import the project layout while connected (Layouts -> Import layout): its 3D panel is
    # the first to subscribe to /tf_static, and must still get world -> robot1/odom.
    page.page.locator('button[title="Layouts"]').first.click(timeout=30_000)
    with page.page.expect_file_chooser(timeout=60_000) as chooser:
        page.page.locator('button[title="Import layout"]').first.click(timeout=30_000)
    chooser.value.set_files(str(LAYOUT))
    # The layout's panel titles (foxglovePanelTitle), in the toolbars.
    assert page.wait_for(lambda: set(TITLES) <= set(panel_titles(page)), 'panel titles')
    # robot1's pose in Raw Messages is one the simulator published, and it changes.
    first = page.wait_for(lambda: raw_pose(page), 'a pose in Raw Messages')
    published = {(m.pose.pose.position.x, m.pose.pose.position.y) for m in list(direct)}
    assert first in published, (first, sorted(published)[-5:])
    later = page.wait_for(lambda: (p := raw_pose(page)) != first and p, 'the pose to change')
    assert later in {(m.pose.pose.position.x, m.pose.pose.position.y) for m in list(direct)}
    # The 3D panel knows the frames: world from /tf_static, the robot's from /tf.
    page.wait_for(lambda: frame_tree(page) == FRAME_TREE, 'the frame tree in the 3D panel')
    assert 'Display frame\nworld' in page.text()
    assert page.problems() == [], page.problems()
    assert 'handshake failed' not in spawn.output(bridge)
    page.page.close()
    assert wait_for(lambda: 'disconnected' in spawn.output(bridge), timeout=10.0)
    assert spawn.stop(bridge) == 0, spawn.output(bridge)


def test_studio_opens_a_recording_and_shows_its_tf_frames(spawn, probe, page, tmp_path):
    odometry = probe.collect(Odometry, ODOM_TOPIC)
    start_robot(spawn, probe)
    recorder = spawn([executable('mcap_record'), '-o', tmp_path / 'run', '/tf', '/tf_static',
                      ODOM_TOPIC], name='mcap_record')
    assert wait_for(lambda: all(f'subscribed {t} [' in spawn.output(recorder)
                                for t in ('/tf', '/tf_static', ODOM_TOPIC))
                    or recorder.poll() is not None, timeout=30.0), spawn.output(recorder)
    seen = len(odometry)
    # About 3 s of driving once the recorder runs (50 Hz odometry).
    assert wait_for(lambda: len(odometry) >= seen + 150, timeout=60.0)
    assert spawn.stop(recorder) == 0, spawn.output(recorder)
    (recording,) = sorted((tmp_path / 'run').glob('*.mcap'))

    page.open()
    with page.page.expect_file_chooser(timeout=60_000) as chooser:
        page.page.get_by_text('Open local file').click()
    chooser.value.set_files(str(recording))
    page.wait_for_text(recording.name)
    page.wait_for(lambda: re.search(r'\n/tf\ntf2_msgs/msg/TFMessage\n\d', page.text()),
                  "/tf in the recording's topics")
    # A point in the middle of the recording: click the middle of the playback scrubber.
    scrubber = page.page.locator('[class*="Slider-root"]').first
    box = scrubber.bounding_box()
    before = page.page.locator('[data-testid="PlaybackTime-text"] input').input_value()
    scrubber.click(position={'x': box['width'] * 0.5, 'y': box['height'] / 2})
    page.wait_for(lambda: page.page.locator(
        '[data-testid="PlaybackTime-text"] input').input_value() != before, 'the seek')
    # Raw Messages shows the odometry of that point: its stamp is near the middle.
    with open(recording, 'rb') as stream:
        statistics = make_reader(stream).get_summary().statistics
    start_s, end_s = statistics.message_start_time * 1e-9, statistics.message_end_time * 1e-9
    middle = 0.5 * (start_s + end_s)

    def stamp_shown() -> float | None:
        match = re.search(r'Odometry @ (\d+)\.(\d+) sec', page.text())
        return int(match[1]) + int(match[2]) * 10.0 ** -len(match[2]) if match else None

    stamp_s = page.wait_for(lambda: (s := stamp_shown()) and abs(s - middle) < 0.2 * (
        end_s - start_s) and s, f'an odometry stamp near the middle ({middle:.3f} s) of '
        f'{start_s:.3f}..{end_s:.3f} s in Raw Messages')
    assert start_s <= stamp_s <= end_s
    page.wait_for(lambda: frame_tree(page) == FRAME_TREE, 'the frame tree in the 3D panel')
    assert page.problems() == [], page.problems()
