"""Errors of the bag code: all are ValueError subclasses with a one-line message."""


class BagError(ValueError):
    """A bag cannot be written or read as asked (one-line message, no traceback needed)."""


class BagExistsError(BagError, FileExistsError):
    """The output directory of a new bag exists already (bags are never overwritten)."""


class NotABagError(BagError):
    """The path is not a rosbag2 directory nor an MCAP file."""


class UnsupportedBagError(BagError):
    """A rosbag2 bag this reader does not handle (e.g. sqlite3 storage)."""


class CorruptBagError(BagError):
    """Part of a bag is damaged (raised only by a reader in strict mode)."""


class TopicNotFoundError(BagError):
    """A topic asked for is not in the bag."""


class WriteError(BagError, OSError):
    """The file system refused a chunk (disk full, I/O error).

    ``lost``: topic -> messages of that chunk, which are not in the bag; the file is cut back to the chunk
    before, so that what was written before stays readable and writing can go on.
    """

    def __init__(self, message: str, lost: dict[str, int]):
        super().__init__(message)
        self.lost = lost
