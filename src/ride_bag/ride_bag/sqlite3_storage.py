"""A rosbag2 sqlite3 file (``.db3``) as a :class:`ride_bag.storage.Storage`.

The file is read with the standard library's :mod:`sqlite3`.

Every distribution's schema is read (``shared/ROS2_NOTES.md`` 10.1): ``messages(id, topic_id,
timestamp, data)`` and ``topics(id, name, type, serialization_format[, offered_qos_profiles
[, type_description_hash]])``; from Humble on ``schema(schema_version, ros_distro)`` and
``metadata`` (rosbag2's serialized metadata, last row wins); from Iron on
``message_definitions``. The version is taken from the content, as rosbag2 does. Messages
compressed one by one (rosbag2 ``MESSAGE`` mode, zstd frames) are decompressed on reading;
``timestamp`` is the receive time, so log and publish time are the same.

Opening is ``immutable=1`` (no lock, nothing written beside the file), so that
a file still being recorded is read as it stands (a half-written transaction shows as damage,
and is reported as such); only when a write-ahead log holds rows not yet in the file (else they
would be missed) read-only ``mode=ro``, for which SQLite creates the ``-shm`` index beside a
WAL file that lacks one (a read-only directory gets a temporary copy instead). A damaged
table is scanned around its unreadable pages (rows skipped and listed), so that everything
readable is read. The connection is not bound to the thread that opened it (the player reads
in its worker thread), and is used by one thread at a time.
"""

from __future__ import annotations

from pathlib import Path
import shutil
import sqlite3
import tempfile
from typing import Any, override
import urllib.parse

import numpy as np

from . import qos as qos_mod
from .definitions import normalize_type_name
from .errors import BagError, CorruptBagError, NotABagError
from .storage import Decompressor, FileTopic, Storage, batch_of, first_line

#: Message ids read in one query on the vectorised path (a window of the id range).
FETCH_ROWS = 1 << 15
_ERAS = {1: 'Dashing/Eloquent', 2: 'Foxy/Galactic', 3: 'Humble', 4: 'Iron or later'}
_WAL_HEADER_BYTE = 18          # 1 = rollback journal, 2 = WAL (the file's own property)


def _uri(path: Path, mode: str) -> str:
    return f'file:{urllib.parse.quote(str(path.resolve()))}?{mode}'


def _is_busy(e: BaseException) -> bool:
    text = str(e).lower()
    return 'locked' in text or 'busy' in text



def _distinct(ids) -> list[int]:
    """Return the distinct topic ids of a block, ascending (``np.unique`` would load ``numpy.ma``)."""
    return sorted(set(ids.tolist()))

class Sqlite3Storage(Storage):
    """A rosbag2 sqlite3 file as a :class:`~ride_bag.storage.Storage`."""

    format = 'sqlite3'

    def __init__(self, path: Path, report, *, compression_mode: str = ''):
        super().__init__(path, report)
        self._tmp: tempfile.TemporaryDirectory | None = None
        self.db = self._connect()
        try:
            self._read_schema()
        except sqlite3.DatabaseError as e:
            self.close()
            raise CorruptBagError(self._damaged(e)) from None
        except BagError:
            self.close()
            raise
        except (TypeError, ValueError, OverflowError) as e:
            self.close()
            raise CorruptBagError(f'{self.path}: damaged rosbag2 tables ({first_line(e)})') from None
        except BaseException:
            self.close()
            raise
        self.message_compressed = compression_mode.upper() == 'MESSAGE' or self._first_is_zstd()
        if self.message_compressed:
            self._decompress = Decompressor()

    # -- opening ----------------------------------------------------------------------------
    def _damaged(self, e: BaseException) -> str:
        text = first_line(e)
        if _is_busy(e):
            return (f'{self.path}: the sqlite3 database is locked ({text}): probably still being '
                    f'recorded; stop the recording or copy the file, then read it')
        if 'not a database' in text:
            return (f'{self.path}: an SQLite database whose header is damaged ({text}): nothing in it '
                    f'can be reached')
        return (f'{self.path}: the sqlite3 database is damaged ({text}): the recording probably '
                f'crashed; its rows cannot be reached')

    def _connect(self) -> sqlite3.Connection:
        p = self.path
        with open(p, 'rb') as f:
            header = f.read(100)
        wal = p.with_name(p.name + '-wal')
        journal = p.with_name(p.name + '-journal')
        pending_wal = len(header) > _WAL_HEADER_BYTE and header[_WAL_HEADER_BYTE] == 2 and \
            wal.is_file() and wal.stat().st_size > 0
        if pending_wal:
            try:
                db = sqlite3.connect(_uri(p, 'mode=ro'), uri=True, timeout=1.0, check_same_thread=False)
                db.execute('SELECT count(*) FROM sqlite_master').fetchone()
                return db
            except sqlite3.OperationalError as e:
                if _is_busy(e):
                    raise CorruptBagError(self._damaged(e)) from None
                # a read-only directory without the -shm file: read a copy of the three files
                self._tmp = tempfile.TemporaryDirectory(prefix='ride_bag_wal_')
                copy = Path(self._tmp.name) / p.name
                for src, dst in ((p, copy), (wal, copy.with_name(copy.name + '-wal'))):
                    shutil.copyfile(src, dst)
                shm = p.with_name(p.name + '-shm')
                if shm.is_file():
                    shutil.copyfile(shm, copy.with_name(copy.name + '-shm'))
                self.report(f'{p.name}: its write-ahead log holds rows not yet in the file and '
                            f'the directory is read-only: read from a temporary copy')
                return sqlite3.connect(_uri(copy, 'mode=ro'), uri=True, timeout=1.0, check_same_thread=False)
        if journal.is_file() and journal.stat().st_size > 0:
            self.report(f'{p.name}: a journal beside it (the recording stopped inside a '
                        f'transaction): the rows of that transaction may be missing')
        return sqlite3.connect(_uri(p, 'immutable=1'), uri=True, check_same_thread=False)

    def _tables(self) -> set[str]:
        return {r[0] for r in self.db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}

    def _columns(self, table: str) -> list[str]:
        return [r[1] for r in self.db.execute(f'PRAGMA table_info({table})')]

    def _read_schema(self) -> None:
        tables = self._tables()
        self.tables = tables
        if 'topics' not in tables:
            listed = ', '.join(sorted(tables)) or 'none'
            if 'messages' in tables:
                raise CorruptBagError(f'{self.path}: a rosbag2 sqlite3 file without its topics table '
                                      f'(tables: {listed}): which topic a message belongs to is lost')
            raise NotABagError(f'{self.path}: not a bag: an SQLite database without rosbag2\'s topics '
                               f'and messages tables (tables: {listed})')
        columns = self._columns('topics')
        self.ros_distro_recorded = ''
        if 'schema' in tables:
            row = self.db.execute('SELECT schema_version, ros_distro FROM schema').fetchone()
            self.schema_version = int(row[0]) if row and isinstance(row[0], int) else 3
            self.ros_distro_recorded = str(row[1] or '') if row else ''
        else:
            self.schema_version = 2 if 'offered_qos_profiles' in columns else 1
        wanted = ['id', 'name', 'type', 'serialization_format', 'offered_qos_profiles',
                  'type_description_hash']
        have = [c for c in wanted if c in columns]
        for needed in wanted[:3]:
            if needed not in have:
                raise CorruptBagError(f'{self.path}: the topics table has no {needed} column')
        definitions = {}
        if 'message_definitions' in tables:
            for type_name, encoding, text in self.db.execute(
                    'SELECT topic_type, encoding, encoded_message_definition FROM message_definitions'):
                definitions[str(type_name)] = (str(encoding or ''), str(text or ''))
        self._topics: dict[int, FileTopic] = {}
        for row in self.db.execute(f'SELECT {", ".join(have)} FROM topics ORDER BY id'):
            r = dict(zip(have, row))
            raw_type = str(r['type'] or '')
            try:
                type_name = normalize_type_name(raw_type)
            except ValueError:
                type_name = raw_type
            try:
                offers = qos_mod.parse_offers(r.get('offered_qos_profiles') or '')
            except ValueError:
                offers = []
            encoding, text = definitions.get(type_name, definitions.get(raw_type, ('', '')))
            self._topics[int(r['id'])] = FileTopic(
                name=str(r['name']), type=type_name, offered_qos_profiles=offers,
                type_hash=str(r.get('type_description_hash') or ''),
                serialization_format=str(r.get('serialization_format') or 'cdr'),
                schema_encoding=encoding, definition=text)
        self.metadata_texts = []
        if 'metadata' in tables:
            self.metadata_texts = [str(t) for (t,) in self.db.execute('SELECT metadata FROM metadata ORDER BY id')
                                   if t]
        if 'messages' not in tables:
            self.report(f'{self.path.name}: no messages table (the recording stored nothing)')
            return
        self._count()

    def _count(self) -> None:
        """Return the counts and first/last times per topic, in SQL; around damage by scanning."""
        try:
            rows = self.db.execute('SELECT topic_id, count(*), min(timestamp), max(timestamp) '
                                   'FROM messages GROUP BY topic_id').fetchall()
        except sqlite3.DatabaseError as e:
            if _is_busy(e):
                raise
            rows = self._count_by_scan()
        if not all(type(v) is int for row in rows for v in row):
            rows = self._count_by_scan()         # damaged values: counted from the rows that are sound
        for topic_id, n, first, last in rows:
            t = self._topics.get(topic_id)
            if t is None:
                self.report(f'{self.path.name}: {n} messages of a topic id {topic_id} that the '
                            f'topics table does not list; left out')
                continue
            t.message_count, t.first_ns, t.last_ns = int(n), int(first), int(last)

    def _count_by_scan(self):
        counts: dict[int, list[int]] = {}
        for block in self._scan(None, data=False):
            tids, ts = block['topic_id'], block['timestamp']
            for tid in _distinct(tids):
                sel = ts[tids == tid]
                c = counts.setdefault(int(tid), [0, int(sel.min()), int(sel.max())])
                c[0] += sel.size
                c[1], c[2] = min(c[1], int(sel.min())), max(c[2], int(sel.max()))
        return [(tid, *c) for tid, c in counts.items()]

    def _first_is_zstd(self) -> bool:
        if 'messages' not in self.tables:
            return False
        try:
            row = self.db.execute('SELECT substr(data, 1, 4) FROM messages LIMIT 1').fetchone()
        except sqlite3.DatabaseError:
            return False
        return bool(row) and isinstance(row[0], bytes) and row[0] == b'\x28\xb5\x2f\xfd'

    # -- what the file holds ----------------------------------------------------------------
    @override
    def topics(self) -> list[FileTopic]:
        return list(self._topics.values())

    @override
    def describe(self) -> str:
        era = _ERAS.get(self.schema_version, 'unknown')
        distro = f', recorded on {self.ros_distro_recorded}' if self.ros_distro_recorded else ''
        return f'rosbag2 sqlite3, schema {self.schema_version} ({era}){distro}'

    @property
    @override
    def ros_distro(self) -> str:
        return self.ros_distro_recorded

    @override
    def metadata_records(self) -> list[str]:
        return list(self.metadata_texts)

    # -- reading ----------------------------------------------------------------------------
    def _ids(self, selection: dict[str, str]) -> dict[int, str]:
        return {tid: t.name for tid, t in self._topics.items() if selection.get(t.name) == t.type}

    def _scan(self, topic_ids, *, data: bool = True, ids: bool = False):
        """Yield the messages of ``topic_ids`` (all if None) in blocks, in id order, one id window at a time.

        A block is ``{'id', 'topic_id', 'timestamp', 'data'}`` (the columns asked for; ``topic_id``
        when more than one topic may come). A window that fails is read again row by row, so that
        only the rows on unreadable pages are lost, and those are reported.
        """
        cols = (['id'] if ids else []) + (['topic_id'] if topic_ids is None or len(topic_ids) > 1 else []) + \
            ['timestamp'] + (['data'] if data else [])
        where = '' if topic_ids is None else \
            f' AND topic_id IN ({", ".join(str(int(t)) for t in topic_ids)})'
        window_sql = f'SELECT {", ".join(cols)} FROM messages WHERE id >= ? AND id < ?{where}'
        row_sql = f'SELECT {", ".join(cols)} FROM messages WHERE id = ?{where}'
        try:
            lo, top = self.db.execute('SELECT min(id), max(id) FROM messages').fetchone()
        except sqlite3.DatabaseError as e:
            if _is_busy(e):
                raise
            lo, top = 0, None
            self.report(f'{self.path.name}: the messages table is damaged ({first_line(e)}); '
                        f'read id by id where it can be')
        if lo is None:
            return
        lo = lo if isinstance(lo, int) else 0
        top = top if isinstance(top, int) else lo + (1 << 24)
        budget = 1 << 17                 # single-row reads allowed around damage
        while lo <= top:
            hi = lo + FETCH_ROWS
            try:
                rows = self.db.execute(window_sql, (lo, hi)).fetchall()
            except sqlite3.DatabaseError as e:
                if _is_busy(e):
                    self.report(f'{self.path.name}: the database became locked while reading '
                                f'({first_line(e)}); the rest is not read')
                    return
                rows, lost, end = [], 0, min(hi, top + 1)
                if budget <= 0:          # enough single-row reads: the window is given up
                    lost = end - lo
                else:
                    budget -= end - lo
                    for i in range(lo, end):
                        try:
                            rows.extend(self.db.execute(row_sql, (i,)).fetchall())
                        except sqlite3.DatabaseError:
                            lost += 1
                if lost:
                    self.report(f'{self.path.name}: message ids {lo} to {end - 1}: {lost} could not be '
                                f'read ({first_line(e)}); their rows are skipped')
            if rows:
                block = _block(rows, cols)
                if block is None:
                    good = [r for r in rows if _row_ok(r, cols)]
                    self.report(f'{self.path.name}: {len(rows) - len(good)} message rows with damaged values '
                                f'between ids {lo} and {hi - 1}; left out')
                    block = _block(good, cols)
                if block is not None:
                    yield block
                lo = hi
                continue
            try:                         # an empty window: on to the next id there is
                nxt = self.db.execute('SELECT min(id) FROM messages WHERE id >= ?', (hi,)).fetchone()[0]
            except sqlite3.DatabaseError:
                nxt = hi
            if nxt is None:
                return
            lo = max(int(nxt), hi)

    @override
    def batches(self, selection):
        ids = self._ids(selection)
        if not ids or 'messages' not in self.tables:
            return
        for block in self._scan(ids):
            datas, ts = block['data'], block['timestamp']
            tids = block.get('topic_id')
            groups = [(next(iter(ids)), None)] if tids is None else \
                [(t, tids == t) for t in _distinct(tids)]
            for tid, mask in groups:
                payloads = datas if mask is None else [d for d, m in zip(datas, mask) if m]
                times = ts if mask is None else ts[mask]
                try:
                    batch = batch_of(ids[tid], payloads, times)
                except TypeError:        # a damaged row whose data is not a blob
                    good = [k for k, d in enumerate(payloads) if type(d) is bytes]
                    self.report(f'{self.path.name}: {len(payloads) - len(good)} messages of {ids[tid]} '
                                f'whose data is not a blob; left out')
                    batch = batch_of(ids[tid], [payloads[k] for k in good], times[good])
                if self.message_compressed:
                    try:
                        batch = self._decompress.batch(batch)
                    except ValueError as e:
                        batch = self._decompress_each(batch, e)
                yield batch

    def _decompress_each(self, batch, error):
        keep, out = [], []
        for i, p in enumerate(batch.payloads()):
            try:
                out.append(self._decompress(p))
                keep.append(i)
            except ValueError:
                pass
        self.report(f'{self.path.name}: {batch.topic}: {len(batch) - len(keep)} messages cannot '
                    f'be decompressed ({error}); left out')
        return batch_of(batch.topic, out, batch.log_time_ns[keep])

    @override
    def messages(self, selection, start_ns=None, end_ns=None):
        ids = self._ids(selection)
        if not ids or 'messages' not in self.tables:
            return
        where = [f'topic_id IN ({", ".join(str(t) for t in ids)})']
        args = []
        if start_ns is not None:
            where.append('timestamp >= ?')
            args.append(int(start_ns))
        if end_ns is not None:
            where.append('timestamp <= ?')
            args.append(int(end_ns))
        sql = f'SELECT id, topic_id, timestamp, data FROM messages WHERE {" AND ".join(where)} ' \
              f'ORDER BY timestamp, id'
        done = (-(1 << 63), -(1 << 63))
        try:
            for mid, tid, ts, data in self.db.execute(sql, args):
                if type(data) is not bytes or type(ts) is not int or tid not in ids:
                    continue
                done = (ts, mid)
                payload = self._payload(ids[tid], data)
                if payload is not None:
                    yield ts, ts, ids[tid], payload
            return
        except sqlite3.DatabaseError as e:
            if _is_busy(e):
                self.report(f'{self.path.name}: the database became locked while reading '
                            f'({first_line(e)}); the rest is not read')
                return
            self.report(f'{self.path.name}: reading in time order failed ({first_line(e)}); '
                        f'the rest is read in file order and sorted')
        rest = []
        only = next(iter(ids))
        for block in self._scan(ids, ids=True):
            tids = block['topic_id'].tolist() if 'topic_id' in block else [only] * len(block['data'])
            for mid, tid, t, data in zip(block['id'].tolist(), tids, block['timestamp'].tolist(),
                                         block['data']):
                if type(data) is bytes and (t, mid) > done and (start_ns is None or t >= start_ns) \
                        and (end_ns is None or t <= end_ns):
                    rest.append((t, mid, tid, data))
        rest.sort(key=lambda r: (r[0], r[1]))
        for t, _, tid, data in rest:
            payload = self._payload(ids[tid], data)
            if payload is not None:
                yield t, t, ids[tid], payload

    def _payload(self, topic: str, data: bytes):
        if not self.message_compressed:
            return data
        try:
            return self._decompress(data)
        except ValueError as e:
            self.report(f'{self.path.name}: {topic}: a message cannot be decompressed ({e}); left out')
            return None

    @override
    def close(self) -> None:
        db = getattr(self, 'db', None)
        if db is not None:
            db.close()
            self.db = None       # type: ignore[assignment]  # closed: nothing is read after close()
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None


def _row_ok(row, cols: list[str]) -> bool:
    return all(type(v) is (bytes if c == 'data' else int) for c, v in zip(cols, row))


def _block(rows, cols: list[str]):
    """Return the columns of fetched rows as arrays, or None when a value has the wrong type (damage).

    ``data`` is a list of bytes.
    """
    out: dict[str, Any] = {}
    for c, values in zip(cols, zip(*rows)):
        if c == 'data':          # checked where the payloads are joined
            out[c] = values
            continue
        try:
            out[c] = np.array(values, dtype=np.int64)
        except (TypeError, ValueError, OverflowError):
            return None
    return out
