"""Exceptions of the bag tools: one root, :class:`BagError` (below
:class:`spline_msgs_py.errors.SplineMsgsError`), with specific subclasses."""

from __future__ import annotations

from spline_msgs_py.errors import SplineMsgsError

__all__ = [
    "BagError",
    "BagExistsError",
    "BagFormatError",
    "BagInUseError",
    "BagStateError",
]


class BagError(SplineMsgsError):
    """Root of every error raised by :mod:`spline_msgs_py.bag`."""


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


class BagFormatError(BagError):
    """A bag directory or one of its files cannot be read as a rosbag2 MCAP bag."""


class BagStateError(BagError):
    """An operation does not fit the writer's state (finished writer, unknown topic)."""
