"""rosbag2 bag metadata (version 9, Jazzy): ``metadata.yaml`` and ``serialized_metadata``.

``metadata.yaml`` is ``{rosbag2_bagfile_information: <metadata>}``; the MCAP metadata record
``rosbag2`` holds ``<metadata>`` alone under the key ``serialized_metadata``. Times are integer
nanoseconds (``duration.nanoseconds``, ``starting_time.nanoseconds_since_epoch``); per topic
``offered_qos_profiles`` is a YAML sequence of profiles with string enums.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from kin_ros.bag.errors import BagError
from kin_ros.bag.qos_yaml import QOS_KEYS, parse_qos_profiles

VERSION = 9
STORAGE_IDENTIFIER = 'mcap'
ROOT_KEY = 'rosbag2_bagfile_information'


def build(*, files: list[dict], topics: list[dict], ros_distro: str = 'jazzy',
          compression: str = 'none') -> dict[str, Any]:
    """Return the metadata mapping of a bag, in rosbag2's key order.

    ``files``: dicts with path, starting_time_ns, duration_ns, message_count. ``topics``: dicts
    with name, type, serialization_format, offered_qos_profiles (list of dicts),
    type_description_hash, message_count. ``compression`` is the MCAP chunk compression, which
    rosbag2 does not list in ``compression_format`` (that field is for its own file/message
    compression), so it stays empty here.
    """
    del compression
    used = [f for f in files if f['message_count']] or files[:1]
    start = min((f['starting_time_ns'] for f in used), default=0)
    end = max((f['starting_time_ns'] + f['duration_ns'] for f in used), default=0)
    return {
        'version': VERSION,
        'storage_identifier': STORAGE_IDENTIFIER,
        'duration': {'nanoseconds': int(end - start)},
        'starting_time': {'nanoseconds_since_epoch': int(start)},
        'message_count': int(sum(f['message_count'] for f in files)),
        'topics_with_message_count': [
            {'topic_metadata': {
                'name': t['name'], 'type': t['type'],
                'serialization_format': t['serialization_format'],
                'offered_qos_profiles': [{k: p[k] for k in QOS_KEYS}
                                         for p in t['offered_qos_profiles']],
                'type_description_hash': t['type_description_hash']},
             'message_count': int(t['message_count'])} for t in topics],
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [f['path'] for f in files],
        'files': [{'path': f['path'],
                   'starting_time': {'nanoseconds_since_epoch': int(f['starting_time_ns'])},
                   'duration': {'nanoseconds': int(f['duration_ns'])},
                   'message_count': int(f['message_count'])} for f in files],
        'custom_data': None,
        'ros_distro': ros_distro,
    }


class _Dumper(yaml.SafeDumper):
    """Indent sequences inside mappings, as yaml-cpp does (a list item under a key)."""

    def increase_indent(self, flow: bool = False, indentless: bool = False):
        return super().increase_indent(flow, False)


def _dump(data: Any) -> str:
    return yaml.dump(data, Dumper=_Dumper, sort_keys=False, default_flow_style=False,
                     allow_unicode=True, width=1 << 16)


def serialized_metadata(metadata: dict[str, Any]) -> str:
    """Return the ``serialized_metadata`` text of the ``rosbag2`` MCAP metadata record."""
    return _dump(metadata)


def metadata_yaml(metadata: dict[str, Any]) -> str:
    """Return the text of ``metadata.yaml``."""
    return _dump({ROOT_KEY: metadata})


def validate(metadata: Any, where: str | Path) -> dict[str, Any]:
    """Check the fields we use and return the metadata; raise BagError naming ``where``."""
    if not isinstance(metadata, dict):
        raise BagError('bag metadata is not a mapping: repair or delete the file', where)
    try:
        int(metadata['version'])
        files = metadata.get('relative_file_paths') or [
            f['path'] for f in metadata.get('files', [])]
        if not isinstance(files, list) or not all(isinstance(f, str) for f in files):
            raise TypeError('relative_file_paths is not a list of names')
        for t in metadata.get('topics_with_message_count') or []:
            tm = t['topic_metadata']
            str(tm['name'])
            str(tm['type'])
            parse_qos_profiles(tm.get('offered_qos_profiles'))
    except (KeyError, TypeError, ValueError) as err:
        raise BagError(f'not valid rosbag2 metadata ({type(err).__name__}: {err}): repair or '
                       f'delete it, or open the .mcap file directly', where) from None
    return metadata


def read_metadata_yaml(path: str | Path) -> dict[str, Any]:
    """Read and check ``metadata.yaml``; return the inner metadata mapping."""
    path = Path(path)
    try:
        data = yaml.load(path.read_text(encoding='utf-8'),
                         Loader=getattr(yaml, 'CSafeLoader', yaml.SafeLoader))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as err:
        problem = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise BagError(f'cannot parse metadata.yaml ({problem}): repair or delete it, or open '
                       f'the .mcap file directly', path) from None
    if not isinstance(data, dict) or ROOT_KEY not in data:
        raise BagError(f'no {ROOT_KEY} mapping: not a rosbag2 metadata.yaml; repair or delete '
                       f'it, or open the .mcap file directly', path)
    return validate(data[ROOT_KEY], path)
