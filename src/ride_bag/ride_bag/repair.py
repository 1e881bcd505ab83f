"""Repair a bag that a crash, a kill or damage left incomplete.

Rewrite what can be read as a complete bag (``ridecomfort bag repair``).

What ``ros2 bag reindex`` does for a bag without ``metadata.yaml`` (it rebuilds the YAML from the
storage files, and keeps them as they are), plus what ``mcap recover`` does for an MCAP file
without a summary (it copies every readable chunk into a new, indexed file). The repaired bag
is a new rosbag2 directory written by :class:`ride_bag.writer.BagWriter`:

* every message of every readable chunk (and unchunked messages), file by file, in file order,
  with its log and publish time and raw CDR bytes; a chunk that fails its CRC or cannot be
  decompressed, and the record a kill cut short, are left out (listed in the result);
* every topic (channel) of the files, with its schema, QoS offers and type hash, even those
  without messages;
* complete MCAP files (message and chunk indexes, statistics, summary, footer, the ``rosbag2``
  metadata records), one per original file, and a v9 ``metadata.yaml`` (what ``ros2 bag info``
  reads) counting what is there;
* ``custom_data`` as the bag had it (the last ``rosbag2`` record, or the original
  metadata.yaml), with the recorder's loss counters as of their last record
  (:mod:`ride_bag.loss`; ``written`` set to what was recovered) and ``ride_bag.repaired_from``.

The original is never changed: the repaired bag goes to a new directory (default
``<bag>-repaired`` beside it), or, with ``in_place``, takes the bag's place while the original
is moved to ``<bag>.orig`` (both paths are in the result).
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
import shutil

from ride_common.argument_error import ArgumentNote

from . import loss as loss_mod
from .errors import BagError, BagExistsError
from .reader import BagReader
from .writer import BagWriter


@dataclasses.dataclass
class RepairResult:
    """What :func:`repair_bag` did (``as_dict`` for JSON)."""

    path: str                         # the bag given
    repaired: bool                    # False: it was complete, nothing written
    out: str | None = None            # the repaired bag
    original: str | None = None       # where the original is now (in place: <bag>.orig)
    message_count: int = 0            # messages in the repaired bag
    topics: dict = dataclasses.field(default_factory=dict)     # topic -> messages
    start_ns: int | None = None
    end_ns: int | None = None
    files: list = dataclasses.field(default_factory=list)
    left_out: list = dataclasses.field(default_factory=list)   # the damage found, one line each
    cut: list = dataclasses.field(default_factory=list)        # truncated file tails

    def as_dict(self) -> dict:
        """Return the report as a JSON-friendly dict."""
        return dataclasses.asdict(self)


def default_output(path: Path) -> Path:
    """``<bag>-repaired`` beside the bag (a bare ``x.mcap``: ``x-repaired``)."""
    name = path.name[:-len('.mcap')] if path.is_file() and path.name.endswith('.mcap') else path.name
    return path.with_name(f'{name}-repaired')


def needs_repair(reader: BagReader) -> bool:
    """Return True unless the bag is whole.

    Whole: every file is finished, nothing is damaged and a directory has its metadata.yaml.
    """
    return not reader.complete or (reader.kind != 'file' and reader.metadata is None)


def repair_bag(path: str | os.PathLike, out: str | os.PathLike | None = None, *,
               in_place: bool = False, force: bool = False) -> RepairResult:
    """Rewrite the bag at ``path`` (a directory, its metadata.yaml or a bare ``.mcap``) as a complete bag.

    See the module docstring.

    :param out: the new bag directory (must not exist); default ``<bag>-repaired``.
    :param in_place: the repaired bag replaces the original, which is moved to ``<bag>.orig``
        (a bag directory only; not with ``out``).
    :param force: rewrite even a complete bag (e.g. to rebuild its indexes).
    :raises BagError: (one line) not a bag, an output that exists, a bad combination.
    """
    path = Path(path)
    if path.is_file() and path.name == 'metadata.yaml':
        path = path.parent
    if in_place and out is not None:
        raise BagError(ArgumentNote('', 'in_place', ' and ', 'out', ' exclude each other'))
    if in_place and not path.is_dir():
        raise BagError(ArgumentNote(f'{path}: ', 'in_place', ' repairs a bag directory; a bare .mcap file is '
                                    'repaired into a new bag directory (', 'out', ' DIR)'))
    with BagReader(path) as reader:
        result = RepairResult(path=str(path), repaired=False)
        reader.verify()              # damage inside a chunk: the summary alone cannot tell
        if not needs_repair(reader) and not force:
            result.message_count = reader.message_count
            return result
        if in_place:
            original = path.with_name(path.name + '.orig')
            if os.path.lexists(original):
                raise BagExistsError(f'{original} already exists; the original would be moved '
                                     f'there: move it away first')
            staging = path.with_name(f'.{path.name}.repairing-{os.getpid()}')
            target = staging / path.name
        else:
            target = Path(out) if out is not None else default_output(path)
            if os.path.lexists(target):
                raise BagExistsError(f'{target} already exists; a bag is never overwritten')
            staging = None
        try:
            _copy(reader, target, path, result)
        except BaseException:
            shutil.rmtree(staging or target, ignore_errors=True)
            raise
    if staging is not None:          # in place
        os.rename(path, original)
        os.rename(target, path)
        os.rmdir(staging)
        result.original, result.out = str(original), str(path)
        result.files = [str(path / Path(f).name) for f in result.files]
    else:
        result.original, result.out = str(path), str(target)
    result.repaired = True
    return result


def _copy(reader: BagReader, target: Path, source: Path, result: RepairResult) -> None:
    compression = reader.chunk_compression
    counted = reader.loss()
    custom = loss_mod.strip(reader.custom_data)
    custom['ride_bag.repaired_from'] = str(source.absolute())
    with BagWriter(target, compression=compression, flush_period_s=0.0, custom_data=custom,
                   ros_distro=reader.ros_distro or 'jazzy') as w:
        for t in reader.topics.values():
            w.add_topic(t.name, t.type, offered_qos=t.offered_qos_profiles, type_hash=t.type_hash,
                        definition=(t.schema_encoding, t.definition))
        current = 0
        for index, items in reader.file_chunks():
            if index != current:
                w.split()
                current = index
            by_topic: dict[str, tuple[list, list, list]] = {}
            for topic, log, pub, data in items:
                lists = by_topic.get(topic)
                if lists is None:
                    lists = by_topic[topic] = ([], [], [])
                lists[0].append(bytes(data))
                lists[1].append(log)
                lists[2].append(pub)
            for topic, (datas, logs, pubs) in by_topic.items():
                w.write_many(topic, datas, logs, pubs)
        meta = w.metadata
        if counted is not None and counted['source'] == loss_mod.FINAL:
            w.update_custom_data(loss_mod.to_custom_data(_counters(counted, meta), loss_mod.FINAL))
        elif counted is not None and counted['topics']:
            w.update_custom_data(loss_mod.to_custom_data(
                _counters(counted, meta), f'recovered by bag repair from {counted["source"]}'))
        elif counted is not None:
            w.update_custom_data({loss_mod.SOURCE_KEY: f'recovered by bag repair: '
                                                       f'{counted["source"]}'})
    result.message_count = meta.message_count
    result.topics = {t.name: t.message_count for t in meta.topics}
    if meta.message_count:
        result.start_ns = meta.starting_time_ns
        result.end_ns = meta.starting_time_ns + meta.duration_ns
    result.files = [str(f) for f in w.files]
    result.left_out = list(reader.problems)
    result.cut = reader.cuts


def _counters(counted: dict, meta) -> dict[str, loss_mod.TopicLoss]:
    """Return the recorded counters with ``written`` = the messages now in the bag."""
    counters = {name: loss_mod.TopicLoss(**{k: v for k, v in c.items() if k in loss_mod.COUNTERS})
                for name, c in counted['topics'].items()}
    for t in meta.topics:
        counters.setdefault(t.name, loss_mod.TopicLoss()).written = t.message_count
    return counters
