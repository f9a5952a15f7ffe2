"""The files of a recording: a ``.mcap`` file, or a rosbag2 bag directory's files in order.

A bag directory's ``metadata.yaml`` lists its files; without one, every ``*.mcap`` in it is
read, sorted by split index. A sqlite3 bag is one ``BagError`` naming the conversion.
"""

from __future__ import annotations

import os
from pathlib import Path

import yaml

from kin_ros.bag.errors import BagError
from kin_ros.bag.metadata import read_metadata_yaml, validate

__all__ = ['bag_files']

_SQLITE_HINT = ('a sqlite3 (.db3) rosbag2 bag, not MCAP: kin_ros reads MCAP only; convert it on '
                'a full ROS 2 install with `ros2 bag convert -i BAG -o out.yaml` (out.yaml: '
                '`output_bags: [{uri: BAG_mcap, storage_id: mcap}]`)')



def bag_files(path: str | os.PathLike) -> list[Path]:
    """Return the .mcap files of a recording (a file, or a bag directory) in order."""
    path = Path(path)
    if not path.exists():
        raise BagError('no such file or directory: check the path', path)
    if path.is_file():
        return [path]
    meta_path = path / 'metadata.yaml'
    if meta_path.exists():
        meta = read_metadata_yaml(meta_path)
        if meta.get('storage_identifier') == 'sqlite3':
            raise BagError(f'this is {_SQLITE_HINT}', path)
        names = meta.get('relative_file_paths') or [f['path'] for f in meta.get('files', [])]
        files = [path / Path(n).name for n in names]
        missing = [f for f in files if not f.exists()]
        if missing:
            raise BagError(f'metadata.yaml lists {missing[0].name}, which is missing: restore it '
                           f'or delete metadata.yaml to read the files present', meta_path)
        return files
    files = sorted(path.glob('*.mcap'), key=_split_index)
    if not files:
        if any(path.glob('*.db3')):
            raise BagError(f'this is {_SQLITE_HINT}', path)
        raise BagError('directory holds no .mcap file and no metadata.yaml: not a bag', path)
    return files


def _split_index(p: Path) -> tuple[str, int]:
    stem, _, tail = p.stem.rpartition('_')
    return (stem, int(tail)) if tail.isdigit() else (p.stem, -1)


def _bag_topic_types(path: Path) -> dict[str, str]:
    """Topic -> type from a bag directory's metadata.yaml ({} for a file or none)."""
    meta = path / 'metadata.yaml' if path.is_dir() else None
    if meta is None or not meta.exists():
        return {}
    return _topic_types(read_metadata_yaml(meta))


def _topic_types(meta: dict | None) -> dict[str, str]:
    out = {}
    for t in (meta or {}).get('topics_with_message_count') or []:
        try:
            out[str(t['topic_metadata']['name'])] = str(t['topic_metadata']['type'])
        except (KeyError, TypeError):
            continue
    return out


_LOADER = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)   # libyaml when PyYAML has it


def _parse_serialized(text: str, where: Path) -> dict | None:
    try:
        return validate(yaml.load(text, Loader=_LOADER), where)
    except (yaml.YAMLError, BagError, RecursionError):
        return None
