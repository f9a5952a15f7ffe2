"""Replay as a library (no rclpy): topic selection, read-ahead, pacing, loop, rate, offsets.

``select_topics`` picks and renames the recorded topics; ``PlaybackClock`` maps recording time
to wall time under rate, pause, start offset and loop; ``Player`` reads ahead and hands each
message to a publish callable when it is due; ``ReplayProgress`` draws the progress line. The
``mcap_replay`` node only creates the publishers, the ``~/pause`` service, the ``rate``
parameter and ``/clock`` around them.
"""

from kin_ros.bag.replay.clock import PlaybackClock
from kin_ros.bag.replay.keyboard import SpaceKey
from kin_ros.bag.replay.player import Player, ReplayProgress, topics_that_publish
from kin_ros.bag.replay.readahead import ReadAhead
from kin_ros.bag.replay.topics import SelectionError, TopicSelection, match_topic, select_topics

__all__ = ['PlaybackClock', 'Player', 'ReadAhead', 'ReplayProgress', 'SelectionError',
           'SpaceKey', 'TopicSelection', 'match_topic', 'select_topics', 'topics_that_publish']
