"""What a file is, from its first bytes.

The bag formats the reader opens, and the formats a user may hand it by mistake (a compressed archive, a CSV, a
phone's zip export).

The name of a file says little (``x.bag.active`` is a ROS 1 bag, ``x.db3.zstd`` a compressed
sqlite3 file, a phone export may be called anything), so the reader sniffs the magic bytes
first and only then picks a storage. :func:`sniff` gives the kind and a short description;
:func:`not_a_bag` the one-line error that names what was found and what to do with it.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

MCAP_MAGIC = b'\x89MCAP0\r\n'
SQLITE_MAGIC = b'SQLite format 3\x00'
ROS1_MAGIC = b'#ROSBAG V2.0\n'
ROS1_ANY_VERSION = b'#ROSBAG V'
ZSTD_MAGIC = b'\x28\xb5\x2f\xfd'

#: The kinds the bag reader opens.
BAG_KINDS = ('mcap', 'sqlite3', 'ros1')

# magic prefix -> (kind, description, what to do); the first match wins
_OTHER = (
    (b'BZh', 'bz2', 'a bz2-compressed file', 'decompress it first (bunzip2 -k FILE)'),
    (b'\x04\x22\x4d\x18', 'lz4', 'an LZ4-compressed file', 'decompress it first (lz4 -d FILE)'),
    (b'\x1f\x8b', 'gzip', 'a gzip-compressed file', 'decompress it first (gunzip -k FILE)'),
    (b'\xfd7zXZ\x00', 'xz', 'an xz-compressed file', 'decompress it first (unxz -k FILE)'),
    (b'PK\x03\x04', 'zip', 'a zip archive (a phone app\'s export?)',
     'unzip it; a bag inside opens from its directory, and sensor CSVs go to ridecomfort evaluate'),
    (b'7z\xbc\xaf\x27\x1c', '7z', 'a 7-Zip archive', 'extract it first'),
    (b'\x89HDF\r\n\x1a\n', 'hdf5', 'an HDF5 file', 'export the IMU channels to a CSV for ridecomfort evaluate'),
    (b'PAR1', 'parquet', 'a Parquet table', 'export the IMU channels to a CSV for ridecomfort evaluate'),
    (b'\x93NUMPY', 'npy', 'a numpy array file', 'save it as a CSV for ridecomfort evaluate'),
)


@dataclasses.dataclass(frozen=True)
class Sniffed:
    """What a file holds.

    ``kind`` (``mcap``, ``sqlite3``, ``ros1``, ``zstd``, ``csv`` ...) and a description for messages.
    """

    kind: str
    description: str
    advice: str = ''

    @property
    def is_bag(self) -> bool:
        """True for a bag format the reader opens."""
        return self.kind in BAG_KINDS


def _numeric(cells: list[str]) -> bool:
    """Return True when most cells of a row are numbers (a data row, not prose with commas)."""
    n = 0
    for c in cells:
        try:
            float(c.strip().strip('"').replace(',', '.'))
            n += 1
        except ValueError:
            pass
    return 2 * n >= len(cells)


def _text_kind(head: bytes) -> Sniffed:
    """Classify a text file: a CSV (delimited columns), YAML/JSON, or other text."""
    text = head.decode('utf-8', errors='replace')
    lines = [ln for ln in text.splitlines() if ln.strip()][:6]
    if not lines:
        return Sniffed('text', 'a blank text file')
    first = lines[0].strip()
    if first.startswith('rosbag2_bagfile_information'):
        return Sniffed('yaml', 'a rosbag2 metadata.yaml under another name',
                       'name it metadata.yaml inside the bag directory, or give the directory')
    if first[:1] in '{[':
        return Sniffed('json', 'a JSON file', 'a bag is a directory, .mcap, .db3 or ROS 1 .bag file')
    for sep in (',', ';', '\t'):
        body = [ln for ln in lines if not ln.lstrip().startswith('#')]
        counts = {ln.count(sep) for ln in body}
        if len(counts) == 1 and next(iter(counts)) >= 1 and any(_numeric(ln.split(sep)) for ln in body[1:]):
            n = next(iter(counts)) + 1
            header = [c.strip().strip('"') for c in first.split(sep)][:4]
            shown = ', '.join(header) + (', ...' if n > 4 else '')
            return Sniffed('csv', f'a CSV file ({n} columns: {shown})',
                           'evaluate an acceleration CSV with ridecomfort evaluate FILE')
    if ':' in first and not first.startswith('#'):
        return Sniffed('yaml', 'a YAML or text file', 'a bag is a directory, .mcap, .db3 or ROS 1 .bag file')
    return Sniffed('text', 'a text file', 'a bag is a directory, .mcap, .db3 or ROS 1 .bag file')


def sniff_bytes(head: bytes, size: int | None = None) -> Sniffed:
    """Return what a file starting with ``head`` (its first few hundred bytes) is."""
    if not head:
        return Sniffed('empty', 'an empty file (0 bytes)', 'the recording wrote nothing; record again')
    if head.startswith(MCAP_MAGIC):
        return Sniffed('mcap', 'an MCAP file')
    if head.startswith(SQLITE_MAGIC):
        return Sniffed('sqlite3', 'an SQLite database')
    if head.startswith(ROS1_MAGIC):
        return Sniffed('ros1', 'a ROS 1 bag (format 2.0)')
    if head.startswith(ROS1_ANY_VERSION):
        version = head[len(ROS1_ANY_VERSION):].split(b'\n', 1)[0].decode('ascii', errors='replace')[:10]
        return Sniffed('ros1-old', f'a ROS 1 bag of format {version}',
                       'only format 2.0 is read: migrate it in ROS 1 (rosbag fix IN OUT)')
    if head.startswith(ZSTD_MAGIC):
        return Sniffed('zstd', 'a zstd-compressed file')
    for magic, kind, description, advice in _OTHER:
        if head.startswith(magic):
            return Sniffed(kind, description, advice)
    if MCAP_MAGIC[1:5] in head[:16]:
        return Sniffed('mcap-damaged', 'a file whose MCAP magic is damaged',
                       'restore it from a copy; the first 8 bytes must be the MCAP magic')
    if b'\x00' not in head[:512]:
        return _text_kind(head)
    size_text = f', {size:,} bytes' if size is not None else ''
    return Sniffed('unknown', f'a binary file of unknown format (starts {head[:8].hex(" ")}{size_text})',
                   'a bag is a rosbag2 directory, an .mcap, a .db3 or a ROS 1 .bag file')


def sniff(path: str | os.PathLike) -> Sniffed:
    """Return what the file at ``path`` is (OSError if it cannot be read)."""
    p = Path(path)
    with open(p, 'rb') as f:
        head = f.read(4096)
    return sniff_bytes(head, p.stat().st_size)


def not_a_bag(path, found: Sniffed, what: str = 'not a bag') -> str:
    """Return the one-line refusal of a file that is not a bag: what it is and what to do."""
    advice = f': {found.advice}' if found.advice else ''
    return f'{path}: {what}: {found.description}{advice}'
