"""Exceptions of the recorder package."""
from binpick.errors import BinpickError


class RecordingError(BinpickError):
    """An MCAP file that cannot be read or written; the message says which file and why."""
