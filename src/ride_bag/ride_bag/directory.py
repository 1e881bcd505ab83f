"""The files of a bag path: a rosbag2 directory, a directory without metadata.yaml, one file.

What :class:`ride_bag.reader.BagReader` opens before it reads: metadata.yaml and the order of
the split files (``relative_file_paths``, else the numeric order of their ``_N`` suffix), the
storage of each file told by its first bytes (MCAP, sqlite3, ROS 1), and rosbag2's file
compression (``.mcap.zstd``, ``.db3.zstd``: decompressed to a temporary file).
"""

from __future__ import annotations

from pathlib import Path
import re
import tempfile
from typing import Callable

from .errors import NotABagError, UnsupportedBagError
from .metadata import BagMetadata
from .sniff import Sniffed, not_a_bag, sniff
from .storage import MAX_DECOMPRESSED_BYTES, Storage, first_line

_SUFFIX_N = re.compile(r'_(\d+)\.(?:mcap|db3|bag)(?:\.zstd|\.active)?$')
#: Names of the files a bag directory without metadata.yaml may hold.
_BAG_FILE = re.compile(r'\.(?:mcap|db3)(?:\.zstd)?$|\.bag(?:\.active)?$')
_WHAT = {'.mcap': 'not an MCAP file', '.db3': 'not an sqlite3 bag file', '.bag': 'not a ROS 1 bag'}
_STORAGE_NAMES = {'mcap': 'mcap', 'sqlite3': 'sqlite3', 'ros1': 'ros1'}


def _key(f: Path):
    m = _SUFFIX_N.search(f.name)
    return (0, int(m.group(1)), f.name) if m else (1, 0, f.name)


class BagFiles:
    """The files of one bag and their storages; damage goes to ``problem`` (one line each).

    After :meth:`paths`: ``metadata`` (None without a readable metadata.yaml) and ``kind``.
    """

    def __init__(self, problem: Callable[[str], None]):
        self._problem = problem
        self.metadata: BagMetadata | None = None
        self.kind = ''
        self.file_compressed = False
        self._tmpdir: tempfile.TemporaryDirectory | None = None

    def paths(self, p: Path) -> list[Path]:
        """Return the bag files of path ``p`` (a directory or one file), in order."""
        if p.is_dir():
            return self.directory_files(p)
        self.kind = 'file'
        return [p]

    def close(self) -> None:
        """Remove the decompressed copies."""
        if self._tmpdir is not None:
            self._tmpdir.cleanup()
            self._tmpdir = None

    def storage(self, f: Path, validate_crc: bool, compression_mode: str) -> Storage:
        """Return the storage reading file ``f``.

        Its format is told by its first bytes; a zstd file is decompressed first.
        """
        found = sniff(f)
        if found.kind == 'zstd':
            inner = self._decompress(f)
            found = sniff(inner)
            if not found.is_bag:
                raise NotABagError(not_a_bag(f, Sniffed(found.kind, f'a zstd-compressed file holding '
                                                                    f'{found.description}', found.advice)))
            self.file_compressed = True
            f = inner
        if found.kind == 'mcap':
            from .mcap_storage import McapStorage
            return McapStorage(f, self._problem, validate_crc=validate_crc)
        if found.kind == 'sqlite3':
            from .sqlite3_storage import Sqlite3Storage
            return Sqlite3Storage(f, self._problem, compression_mode=compression_mode)
        if found.kind == 'ros1':
            from .ros1_storage import Ros1Storage
            return Ros1Storage(f, self._problem)
        suffix = next((s for s in _WHAT if f.name.endswith(s)), '')
        raise NotABagError(not_a_bag(f, found, _WHAT.get(suffix, 'not a bag')))

    def directory_files(self, d: Path) -> list[Path]:
        """Return the bag files of directory ``d``: metadata.yaml's list, else the files found."""
        meta_path = d / 'metadata.yaml'
        if meta_path.is_file():
            try:
                self.metadata = BagMetadata.from_yaml(meta_path.read_text(encoding='utf-8'))
            except (ValueError, OSError, UnicodeDecodeError) as e:
                self._problem(f'{meta_path}: unreadable ({first_line(e)}); reading the bag files directly')
        if self.metadata is not None:
            meta = self.metadata
            storage = meta.storage_identifier
            if storage and storage not in _STORAGE_NAMES:
                raise UnsupportedBagError(f'{d}: storage "{storage}" is not supported (mcap and sqlite3 are)')
            mode = meta.compression_mode.upper()
            if mode not in ('', 'NONE', 'FILE', 'MESSAGE'):
                self._problem(f'{d}: compression mode {meta.compression_mode!r} unknown; files read as found')
            fmt = meta.compression_format.lower()
            if mode in ('FILE', 'MESSAGE') and fmt not in ('', 'zstd'):
                raise UnsupportedBagError(f'{d}: {fmt} compression is not supported (zstd is)')
            self.kind = 'directory'
            paths = []
            for rel in meta.relative_file_paths:
                cand = [d / rel, d / Path(rel).name, d / (Path(rel).name + '.zstd')]
                found = next((c for c in cand if c.is_file()), None)
                if found is None:
                    self._problem(f'{d}: file {rel} listed in metadata.yaml is missing')
                    continue
                paths.append(found)
            if paths:
                return paths
        files = [f for f in d.iterdir() if f.is_file() and _BAG_FILE.search(f.name)]
        if not files:
            if self.metadata is not None:
                listed = ', '.join(self.metadata.relative_file_paths) or 'no file'
                raise NotABagError(f'{d}: no bag file in the directory (its metadata.yaml lists {listed})')
            raise NotABagError(f'{d}: not a bag (no metadata.yaml and no .mcap, .db3 or .bag file)')
        if self.metadata is None:
            self.kind = 'directory without metadata.yaml'
            if not meta_path.is_file() and not all(f.name.endswith(('.bag', '.bag.active')) for f in files):
                self._problem(f'{d}: no metadata.yaml (recording did not finish?); '
                              f'reading the bag files directly')
        return sorted(files, key=_key)

    def _decompress(self, path: Path) -> Path:
        import zstandard
        if self._tmpdir is None:
            self._tmpdir = tempfile.TemporaryDirectory(prefix='ride_bag_')
        name = path.name.removesuffix('.zstd')
        out = Path(self._tmpdir.name) / (name if name != path.name else f'{name}.decompressed')
        try:
            with open(path, 'rb') as src, open(out, 'wb') as dst:
                reader = zstandard.ZstdDecompressor().stream_reader(src)
                total = 0
                while chunk := reader.read(1 << 22):
                    total += len(chunk)
                    if total > 64 * MAX_DECOMPRESSED_BYTES:
                        raise NotABagError(f'{path}: decompresses to more than '
                                           f'{64 * MAX_DECOMPRESSED_BYTES:,} bytes; refused')
                    dst.write(chunk)
        except zstandard.ZstdError as e:
            if out.stat().st_size == 0:
                raise NotABagError(f'{path}: a zstd-compressed file that cannot be decompressed '
                                   f'({first_line(e)})') from None
            self._problem(f'{path.name}: its zstd data end early ({first_line(e)}); the part '
                          f'decompressed is read')
        return out
