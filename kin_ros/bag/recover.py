"""Rewrite an unfinished or damaged recording as a valid one (``kin_ros bag recover IN OUT``).

Every intact message of IN (every chunk that was flushed before the recorder died, and every
chunk before and after damaged bytes that passes its checks) is copied to OUT with its schema
text, channel metadata (QoS, type hash), log and publish times and sequence numbers unchanged;
OUT gets chunk indexes, a summary, the ``rosbag2`` metadata record and, for a directory,
``metadata.yaml``. Channels that cannot be decoded here are copied too (as bytes).
"""

from __future__ import annotations

from dataclasses import dataclass, field
import os
from pathlib import Path

from kin_ros.bag.bagfile import BagFile
from kin_ros.bag.errors import BagError
from kin_ros.bag.files import _bag_topic_types, bag_files
from kin_ros.bag.mcapfile import Channel, ReadLimits
from kin_ros.bag.qos_yaml import parse_qos_profiles
from kin_ros.bag.writer import BagWriter


@dataclass
class RecoverReport:
    """What ``recover`` kept: messages per topic, and per input file what was wrong."""

    output: Path
    messages: dict[str, int] = field(default_factory=dict)
    files: dict[str, str] = field(default_factory=dict)

    @property
    def total(self) -> int:
        """Return the number of messages written."""
        return sum(self.messages.values())


def recover(src: str | os.PathLike, dst: str | os.PathLike, *,
            compression: str = 'zstd', limits: ReadLimits | None = None) -> RecoverReport:
    """Copy every readable message of ``src`` into a new, complete recording ``dst``.

    Chunks over ``limits`` (or damaged) are not copied. When nothing of ``src`` can be read,
    ``BagError`` says why and no output is left behind.
    """
    files = bag_files(src)
    if Path(dst).resolve() in {f.resolve() for f in files} or Path(dst).resolve() == Path(
            src).resolve():
        raise BagError('output must differ from the input: give a new path', dst)
    bag_types = _bag_topic_types(Path(src))
    opened = []
    try:
        for file in files:  # every input checked before the output is created
            opened.append(BagFile(file, bag_types, limits))
        report = RecoverReport(output=Path(dst))
        writer = BagWriter(dst, compression=compression)
        try:
            for f in opened:
                added: set[str] = set()

                def add(channel: Channel, f=f, added=added) -> None:
                    if channel.topic in added:
                        return
                    added.add(channel.topic)
                    schema = f.schemas.get(channel.schema_id)
                    try:
                        profiles = parse_qos_profiles(
                            channel.metadata.get('offered_qos_profiles'))
                    except ValueError:
                        profiles = []
                    type_name = f.type_name(channel) or 'unknown'
                    writer.add_topic(
                        channel.topic, type_name, profiles,
                        channel.metadata.get('topic_type_hash') or None,
                        schema_name=schema.name if schema else type_name,
                        schema_encoding=schema.encoding if schema else '',
                        schema_data=schema.data if schema else b'',
                        message_encoding=channel.message_encoding,
                        metadata=dict(channel.metadata))

                for channel in list(f.channels.values()):
                    add(channel)
                for message, channel in f.messages(None):
                    add(channel)
                    writer.write(channel.topic, message.data, message.log_time,
                                 message.publish_time, message.sequence)
                    report.messages[channel.topic] = report.messages.get(channel.topic, 0) + 1
                for channel in list(f.channels.values()):
                    add(channel)
                problems = f.problems()
                report.files[f.path.name] = problems or 'complete'
        finally:
            writer.close()
        unreadable = [(f, f.nothing_readable(0)) for f in opened]
        if not report.total and any(why for _, why in unreadable):
            for path in writer.files + ([writer.directory / 'metadata.yaml']
                                        if writer.directory is not None else []):
                path.unlink(missing_ok=True)
            if writer.directory is not None:
                writer.directory.rmdir()
            f, why = next((f, why) for f, why in unreadable if why)
            raise BagError(f'nothing to recover: {why}', f.path)
    finally:
        for f in opened:
            f.close()
    return report
