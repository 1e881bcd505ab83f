"""A rosbag2 sqlite3 file (``.db3``) as a :class:`ride_bag.storage.Storage`, read with the
standard library's :mod:`sqlite3`.

Every distribution's schema is read (``shared/ROS2_NOTES.md`` 10.1): ``messages(id, topic_id,
timestamp, data)`` and ``topics(id, name, type, serialization_format[, offered_qos_profiles
[, type_description_hash]])``; from Humble on ``schema(schema_version, ros_distro)`` and
``metadata`` (rosbag2's serialized metadata, last row wins); from Iron on
``message_definitions``. The version is taken from the content, as rosbag2 does. Messages
compressed one by one (rosbag2 ``MESSAGE`` mode, zstd frames) are decompressed on reading;
``timestamp`` is the receive time, so log and publish time are the same.

Opening never writes beside the file: read-only (``mode=ro``) when a write-ahead log holds
rows not yet in the file (else they would be missed), ``immutable=1`` otherwise; a database
locked by a recording still running is read as it is, with a problem saying so. A damaged
table is scanned around its unreadable pages (rows skipped and listed), so that everything
readable is read.
"""

from __future__ import annotations

import shutil
import sqlite3
import tempfile
from pathlib import Path
import urllib.parse

import numpy as np

from . import qos as qos_mod
from .definitions import normalize_type_name
from .errors import CorruptBagError, NotABagError
from .storage import Decompressor, FileTopic, Storage, batch_of, first_line

#: Rows fetched at a time on the vectorised path.
FETCH_ROWS = 1 << 15
_ERAS = {1: 'Dashing/Eloquent', 2: 'Foxy/Galactic', 3: 'Humble', 4: 'Iron or later'}
_WAL_HEADER_BYTE = 18          # 1 = rollback journal, 2 = WAL (the file's own property)


def _uri(path: Path, mode: str) -> str:
    return f'file:{urllib.parse.quote(str(path.resolve()))}?{mode}'


def _is_busy(e: BaseException) -> bool:
    text = str(e).lower()
    return 'locked' in text or 'busy' in text


class Sqlite3Storage(Storage):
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
            return f'{self.path}: not an SQLite database after all ({text})'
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
                db = sqlite3.connect(_uri(p, 'mode=ro'), uri=True, timeout=1.0)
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
                return sqlite3.connect(_uri(copy, 'mode=ro'), uri=True, timeout=1.0)
        if journal.is_file() and journal.stat().st_size > 0:
            self.report(f'{p.name}: a journal beside it (the recording stopped inside a '
                        f'transaction): the rows of that transaction may be missing')
        return sqlite3.connect(_uri(p, 'immutable=1'), uri=True)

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
        """Counts and first/last times per topic, in SQL; around damage by scanning."""
        try:
            rows = self.db.execute('SELECT topic_id, count(*), min(timestamp), max(timestamp) '
                                   'FROM messages GROUP BY topic_id').fetchall()
        except sqlite3.DatabaseError as e:
            if _is_busy(e):
                raise
            rows = self._count_by_scan()
        for topic_id, n, first, last in rows:
            t = self._topics.get(topic_id)
            if t is None:
                self.report(f'{self.path.name}: {n} messages of a topic id {topic_id} that the '
                            f'topics table does not list; left out')
                continue
            t.message_count, t.first_ns, t.last_ns = int(n), int(first), int(last)

    def _count_by_scan(self):
        counts: dict[int, list[int]] = {}
        for _, tids, ts, _ in self._scan('topic_id, timestamp', None):
            for tid in np.unique(tids):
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
    def topics(self) -> list[FileTopic]:
        return list(self._topics.values())

    def describe(self) -> str:
        era = _ERAS.get(self.schema_version, 'unknown')
        distro = f', recorded on {self.ros_distro_recorded}' if self.ros_distro_recorded else ''
        return f'rosbag2 sqlite3, schema {self.schema_version} ({era}){distro}'

    @property
    def ros_distro(self) -> str:
        return self.ros_distro_recorded

    def metadata_records(self) -> list[str]:
        return list(self.metadata_texts)

    # -- reading ----------------------------------------------------------------------------
    def _ids(self, selection: dict[str, str]) -> dict[int, str]:
        return {tid: t.name for tid, t in self._topics.items() if selection.get(t.name) == t.type}

    def _scan(self, columns: str, topic_ids, fetch: int = FETCH_ROWS):
        """``(ids, topic_ids, timestamps, values)`` blocks of the messages of ``topic_ids``
        (all if None) in id order. Rows on unreadable pages are skipped and reported: after a
        failure the scan goes on row by row up to the failing row, then at the next readable
        id (found by doubling the step)."""
        where = '' if topic_ids is None else \
            f' AND topic_id IN ({", ".join(str(int(t)) for t in topic_ids)})'
        wants_data = columns.endswith('data')
        sql = f'SELECT id, {columns} FROM messages WHERE id > ?{where} ORDER BY id'
        last = -(1 << 62)
        try:
            max_id = self.db.execute('SELECT max(id) FROM messages').fetchone()[0]
        except sqlite3.DatabaseError:
            max_id = None
        size, careful = fetch, 0
        while True:
            try:
                cur = self.db.execute(sql, (last,))
                while True:
                    rows = cur.fetchmany(size)
                    if not rows:
                        return
                    block = _block(rows, wants_data)
                    if block is None:
                        self.report(f'{self.path.name}: rows with damaged values between ids '
                                    f'{rows[0][0]} and {rows[-1][0]}; left out')
                        block = _block([r for r in rows if _row_ok(r, wants_data)], wants_data)
                    last = int(rows[-1][0]) if isinstance(rows[-1][0], int) else last
                    if block is not None and block[0].size:
                        yield block
                    if careful:
                        careful -= 1
                        if not careful:
                            size = fetch
                            break           # back to whole blocks, from here
            except sqlite3.DatabaseError as e:
                if _is_busy(e):
                    self.report(f'{self.path.name}: the database became locked while reading '
                                f'({first_line(e)}); the rest is not read')
                    return
                if size > 1:                # again row by row, to stop right at the damage
                    size, careful = 1, 256
                    continue
                resume = self._resume_after(last, max_id)
                self.report(f'{self.path.name}: messages after id {max(last, 0)} are unreadable '
                            f'({first_line(e)})' + (f'; skipped up to id {resume}' if resume is not None
                                                    else '; the rest of the table is lost'))
                if resume is None:
                    return
                last, size, careful = resume, fetch, 0

    def _resume_after(self, last: int, max_id) -> int | None:
        """The id after which reading works again (doubling steps from ``last``), or None."""
        step = 1
        start = max(last, 0)
        top = max_id if isinstance(max_id, int) else 1 << 62
        while start + step <= top:
            try:
                row = self.db.execute('SELECT id, topic_id, timestamp, length(data) FROM messages '
                                      'WHERE id > ? ORDER BY id LIMIT 64', (start + step,)).fetchall()
                if row:
                    return start + step
                return None
            except sqlite3.DatabaseError:
                step *= 2
        return None

    def batches(self, selection):
        ids = self._ids(selection)
        if not ids or 'messages' not in self.tables:
            return
        for _, tids, ts, datas in self._scan('topic_id, timestamp, data', ids):
            groups = [(tid, None)] if (tid := int(tids[0])) == int(tids[-1]) and np.all(tids == tid) \
                else [(int(t), tids == t) for t in np.unique(tids)]
            for tid, mask in groups:
                payloads = datas if mask is None else [d for d, m in zip(datas, mask) if m]
                times = ts if mask is None else ts[mask]
                batch = batch_of(ids[tid], payloads, times)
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
                if not isinstance(data, bytes) or not isinstance(ts, int):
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
        for mids, tids, ts, datas in self._scan('topic_id, timestamp, data', ids):
            for mid, tid, t, data in zip(mids.tolist(), tids.tolist(), ts.tolist(), datas):
                if (t, mid) > done and (start_ns is None or t >= start_ns) and \
                        (end_ns is None or t <= end_ns):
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

    def close(self) -> None:
        db = getattr(self, 'db', None)
        if db is not None:
            db.close()
            self.db = None
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None


def _row_ok(row, wants_data: bool) -> bool:
    return isinstance(row[1], int) and isinstance(row[2], int) and \
        (not wants_data or isinstance(row[3], bytes))


def _block(rows, wants_data: bool):
    """Arrays of a fetched block, or None when a value has the wrong type (damage)."""
    if not rows:
        return None
    try:
        cols = list(zip(*rows))
        ids = np.array(cols[0], dtype=np.int64)
        tids = np.array(cols[1], dtype=np.int64)
        ts = np.array(cols[2], dtype=np.int64)
    except (TypeError, ValueError, OverflowError):
        return None
    datas = list(cols[3]) if wants_data else None
    if wants_data and not all(type(d) is bytes for d in datas):
        return None
    return ids, tids, ts, datas
