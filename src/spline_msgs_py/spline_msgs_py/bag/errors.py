"""Exceptions of the bag tools: one root, :class:`BagError` (below
:class:`spline_msgs_py.errors.SplineMsgsError`), with specific subclasses.

Every message names the bag directory or file first and fits on one line, so a command line
prints ``str(exc)`` as it is. :attr:`BagError.exit_code` is the exit code a command line
returns for it: 1 for a bag that cannot be read or repaired, 2 for bad input (a path that
does not exist, a file where a folder is needed).

Tree::

    BagError
    +-- BagExistsError (also FileExistsError)    writer: target already holds a bag
    +-- BagInUseError                            recover: a live writer holds the bag
    +-- BagStateError                            writer: finished, unknown topic
    +-- BagNotFoundError (also FileNotFoundError) the path does not exist       [exit 2]
    +-- BagUsageError (also ValueError)          a file where a folder is needed [exit 2]
    +-- BagTopicError                            a needed topic is not in the bag
    +-- BagFormatError                           not readable as a rosbag2 MCAP bag
        +-- BagTruncatedError                    a data file ends inside a record
        +-- BagCrcError                          a chunk / data / summary CRC mismatch
        +-- BagCorruptError                      a record's framing or content is broken
        +-- BagSchemaError                       a topic has an unexpected type or schema
        +-- BagForeignError                      recover: the folder is not a bag of ours
"""

from __future__ import annotations

from collections.abc import Iterable

from spline_msgs_py.errors import SplineMsgsError

__all__ = [
    "BagCorruptError",
    "BagCrcError",
    "BagError",
    "BagExistsError",
    "BagForeignError",
    "BagFormatError",
    "BagInUseError",
    "BagNotFoundError",
    "BagSchemaError",
    "BagStateError",
    "BagTopicError",
    "BagTruncatedError",
    "BagUsageError",
]


class BagError(SplineMsgsError):
    """Root of every error raised by :mod:`spline_msgs_py.bag`."""

    #: Exit code of a command line that stops on this error (1 failed read/repair, 2 bad input).
    exit_code = 1


class BagExistsError(BagError, FileExistsError):
    """The target directory already holds a bag (``metadata.yaml`` or ``*.mcap``)."""

    def __init__(self, directory: object) -> None:
        super().__init__(
            f"directory {str(directory)!r} already holds a bag (metadata.yaml or *.mcap); "
            "choose a new directory"
        )


class BagInUseError(BagError):
    """A live :class:`~spline_msgs_py.bag.BagWriter` holds the bag directory's lock."""

    def __init__(self, directory: object) -> None:
        super().__init__(
            f"bag {str(directory)!r} is being written by a live process (its directory lock "
            "is held); stop that writer before recovering"
        )


class BagStateError(BagError):
    """An operation does not fit the writer's state (finished writer, unknown topic)."""


class BagNotFoundError(BagError, FileNotFoundError):
    """The bag path (folder or ``.mcap`` file) does not exist."""

    exit_code = 2

    def __init__(self, path: object) -> None:
        super().__init__(f"{path}: no such bag folder or .mcap file")


class BagUsageError(BagError, ValueError):
    """The path exists but is not what the operation takes (e.g. a file where a folder is needed)."""

    exit_code = 2


class BagTopicError(BagError):
    """A topic the caller needs is not in the bag (or has no messages).

    Attributes
    ----------
    topic : str
        The missing topic.
    present : dict of str to str
        Topics the bag does have, name -> type.
    """

    def __init__(self, where: object, topic: str, present: dict[str, str], detail: str = "") -> None:
        self.topic = topic
        self.present = dict(present)
        listing = ", ".join(f"{n} ({t})" for n, t in sorted(present.items())) or "none"
        super().__init__(f"{where}: {detail or f'no {topic}'}; topics present: {listing}")


class BagFormatError(BagError):
    """A bag directory or one of its files cannot be read as a rosbag2 MCAP bag."""


class BagTruncatedError(BagFormatError):
    """A data file ends inside a record: its writer died, or the copy was cut."""


class BagCrcError(BagFormatError):
    """A stored CRC (of a chunk, the data section or the summary) does not match the bytes."""


class BagCorruptError(BagFormatError):
    """A record's framing (opcode, length) or content is broken, e.g. a flipped length field."""


class BagSchemaError(BagFormatError):
    """A topic of the stack has an unexpected type or schema, or its messages do not decode."""


class BagForeignError(BagFormatError):
    """The folder does not hold a bag written by this package or rosbag2 (``recover`` refuses)."""

    def __init__(self, directory: object, reasons: Iterable[str]) -> None:
        self.reasons = tuple(reasons)
        super().__init__(
            f"{directory}: not a bag of ours ({'; '.join(self.reasons)}); left untouched "
            "(pass --force / force=True to recover it anyway)"
        )
