"""The Fast DDS profile the graph daemon gives its own participant, with rclpy blocked."""

import os
import xml.etree.ElementTree as ET

from kin_ros.commands.daemon_server import ANNOUNCE_S, announce_profile

NS = '{http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles}'


def test_the_daemon_announces_every_tenth_of_a_second(monkeypatch):
    for var in ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE'):
        monkeypatch.delenv(var, raising=False)
    monkeypatch.setenv('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
    path = announce_profile()
    try:
        assert os.environ['FASTRTPS_DEFAULT_PROFILES_FILE'] == path
        participant = ET.parse(path).getroot().find(f'{NS}participant')
        assert participant.get('is_default_profile') == 'true'
        period = participant.find(f'{NS}rtps/{NS}builtin/{NS}discovery_config/'
                                  f'{NS}leaseAnnouncement')
        seconds = int(period.find(f'{NS}sec').text) + int(period.find(f'{NS}nanosec').text) / 1e9
        assert seconds == ANNOUNCE_S == 0.1
    finally:
        os.unlink(path)
        os.environ.pop('FASTRTPS_DEFAULT_PROFILES_FILE', None)


def test_a_profile_of_the_users_or_another_rmw_is_left_alone(monkeypatch, tmp_path):
    monkeypatch.setenv('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
    monkeypatch.setenv('FASTRTPS_DEFAULT_PROFILES_FILE', str(tmp_path / 'mine.xml'))
    assert announce_profile() is None
    assert os.environ['FASTRTPS_DEFAULT_PROFILES_FILE'] == str(tmp_path / 'mine.xml')
    monkeypatch.delenv('FASTRTPS_DEFAULT_PROFILES_FILE')
    monkeypatch.setenv('RMW_IMPLEMENTATION', 'rmw_cyclonedds_cpp')
    assert announce_profile() is None
    assert 'FASTRTPS_DEFAULT_PROFILES_FILE' not in os.environ
