"""rosbag2 ``BagMetadata``: the v9 ``metadata.yaml`` we write, and tolerant parsing of v1-v9.

The same mapping (without the ``rosbag2_bagfile_information:`` wrapper) is the value of the
``serialized_metadata`` key of the ``rosbag2`` metadata records inside the ``.mcap`` files.
Keys are emitted in the order of rosbag2's ``yaml.hpp`` encoder.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import yaml

from . import qos as qos_mod
from .yaml_text import safe_load

VERSION = 9
INT64_MAX = 2**63 - 1
WRAPPER = 'rosbag2_bagfile_information'


@dataclasses.dataclass
class TopicMetadata:
    """One topic of metadata.yaml's ``topics_with_message_count`` entry."""

    name: str
    type: str
    serialization_format: str = 'cdr'
    offered_qos_profiles: list[dict] = dataclasses.field(default_factory=list)
    type_description_hash: str = ''
    message_count: int = 0


@dataclasses.dataclass
class FileInformation:
    """One entry of metadata.yaml's ``files``: a bag file's path, start, duration and count."""

    path: str
    starting_time_ns: int = INT64_MAX
    duration_ns: int = 0
    message_count: int = 0


@dataclasses.dataclass
class BagMetadata:
    """The fields of ``metadata.yaml`` (``bag_size`` is not serialised by rosbag2)."""

    version: int = VERSION
    storage_identifier: str = 'mcap'
    duration_ns: int = 0
    starting_time_ns: int = INT64_MAX
    message_count: int = 0
    topics: list[TopicMetadata] = dataclasses.field(default_factory=list)
    compression_format: str = ''
    compression_mode: str = ''
    relative_file_paths: list[str] = dataclasses.field(default_factory=list)
    files: list[FileInformation] = dataclasses.field(default_factory=list)
    custom_data: dict | None = None
    ros_distro: str = ''

    # -- writing (always version 9) ---------------------------------------------------------
    def to_dict(self) -> dict:
        """Return the ``rosbag2_bagfile_information`` mapping as rosbag2 writes it."""
        return {
            'version': VERSION,
            'storage_identifier': self.storage_identifier,
            'duration': {'nanoseconds': int(self.duration_ns)},
            'starting_time': {'nanoseconds_since_epoch': int(self.starting_time_ns)},
            'message_count': int(self.message_count),
            'topics_with_message_count': [
                {'topic_metadata': {
                    'name': t.name,
                    'type': t.type,
                    'serialization_format': t.serialization_format,
                    'offered_qos_profiles': qos_mod.offers_to_yaml_list(t.offered_qos_profiles),
                    'type_description_hash': t.type_description_hash,
                },
                 'message_count': int(t.message_count)}
                for t in self.topics],
            'compression_format': self.compression_format,
            'compression_mode': self.compression_mode,
            'relative_file_paths': list(self.relative_file_paths),
            'files': [
                {'path': f.path,
                 'starting_time': {'nanoseconds_since_epoch': int(f.starting_time_ns)},
                 'duration': {'nanoseconds': int(f.duration_ns)},
                 'message_count': int(f.message_count)}
                for f in self.files],
            'custom_data': dict(self.custom_data) if self.custom_data else None,
            'ros_distro': self.ros_distro,
        }

    def serialized(self) -> str:
        """Return the ``serialized_metadata`` text of a ``rosbag2`` MCAP metadata record."""
        return _dump(self.to_dict())

    def yaml_text(self) -> str:
        """Return the content of ``metadata.yaml``."""
        return _dump({WRAPPER: self.to_dict()})

    def write(self, directory: Path | str) -> Path:
        """Write ``<directory>/metadata.yaml`` atomically (temporary file, fsync, rename)."""
        path = Path(directory) / 'metadata.yaml'
        tmp = path.with_name('metadata.yaml.tmp')
        with open(tmp, 'w', encoding='utf-8') as f:
            f.write(self.yaml_text())
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
        return path

    # -- reading (any version) --------------------------------------------------------------
    @classmethod
    def from_dict(cls, info: dict) -> 'BagMetadata':
        """Parse a ``rosbag2_bagfile_information`` mapping of bag format version 1 to 9.

        Optional and version-dependent keys may be missing; QoS may be a string (v4-v8) or a
        list (v9). Raises ValueError on a structurally broken mapping.
        """
        try:
            return cls._from_dict(info)
        except (TypeError, AttributeError, OverflowError, RecursionError) as e:
            # a key of the wrong shape (a number where a list belongs, a list for a mapping)
            raise ValueError(f'malformed metadata ({str(e).splitlines()[0] if str(e) else type(e).__name__})'
                             ) from None

    @classmethod
    def _from_dict(cls, info: dict) -> 'BagMetadata':
        if not isinstance(info, dict):
            raise ValueError('metadata is not a mapping')
        try:
            version = int(info.get('version', 1))
        except (TypeError, ValueError):
            raise ValueError(f'bad version {info.get("version")!r}') from None
        topics = []
        for entry in info.get('topics_with_message_count') or []:
            tm = (entry or {}).get('topic_metadata') or {}
            if 'name' not in tm or 'type' not in tm:
                raise ValueError('a topic entry lacks name or type')
            try:
                offers = qos_mod.parse_offers(tm.get('offered_qos_profiles'))
            except ValueError:
                offers = []
            topics.append(TopicMetadata(
                name=str(tm['name']), type=str(tm['type']),
                serialization_format=str(tm.get('serialization_format', 'cdr')),
                offered_qos_profiles=offers,
                type_description_hash=str(tm.get('type_description_hash') or ''),
                message_count=int(entry.get('message_count', 0) or 0)))
        files = []
        for f in info.get('files') or []:
            if isinstance(f, dict) and 'path' in f:
                files.append(FileInformation(
                    path=str(f['path']),
                    starting_time_ns=_nested_int(f, 'starting_time', 'nanoseconds_since_epoch',
                                                 INT64_MAX),
                    duration_ns=_nested_int(f, 'duration', 'nanoseconds', 0),
                    message_count=int(f.get('message_count', 0) or 0)))
        custom = info.get('custom_data')
        return cls(
            version=version,
            storage_identifier=str(info.get('storage_identifier', '') or ''),
            duration_ns=_nested_int(info, 'duration', 'nanoseconds', 0),
            starting_time_ns=_nested_int(info, 'starting_time', 'nanoseconds_since_epoch',
                                         INT64_MAX),
            message_count=int(info.get('message_count', 0) or 0),
            topics=topics,
            compression_format=str(info.get('compression_format', '') or ''),
            compression_mode=str(info.get('compression_mode', '') or ''),
            relative_file_paths=[str(p) for p in info.get('relative_file_paths') or []],
            files=files,
            custom_data=dict(custom) if isinstance(custom, dict) else None,
            ros_distro=str(info.get('ros_distro', info.get('ROS_DISTRO', '')) or ''),
        )

    @classmethod
    def from_yaml(cls, text: str) -> 'BagMetadata':
        """Parse a ``metadata.yaml`` text (wrapper key present) or a record's text (absent)."""
        try:
            doc = safe_load(text)
        except yaml.YAMLError as e:
            raise ValueError(f'not valid YAML ({str(e).splitlines()[0]})') from None
        if isinstance(doc, dict) and WRAPPER in doc:
            doc = doc[WRAPPER]
        return cls.from_dict(doc)


def _nested_int(d: dict, key: str, sub: str, default: int) -> int:
    v = d.get(key)
    if isinstance(v, dict):
        v = v.get(sub, default)
    if v is None:
        return default
    try:
        return int(v)
    except (TypeError, ValueError):
        return default


class _Dumper(yaml.SafeDumper):
    """Block style with sequences indented under their key, as yaml-cpp writes them."""

    def increase_indent(self, flow=False, indentless=False):
        return super().increase_indent(flow, False)


def _dump(data) -> str:
    return yaml.dump(data, Dumper=_Dumper, sort_keys=False, default_flow_style=False,
                     allow_unicode=True, width=1 << 16)
