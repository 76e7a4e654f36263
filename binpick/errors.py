"""Exceptions of the binpick core library."""


class BinpickError(Exception):
    """Base of binpick's own errors."""


class MalformedMessage(BinpickError):
    """A payload that does not decode into the message its key carries, or breaks its contract.

    ``reason`` is a short slug (``parse``, ``length``, ``non_finite``, ...) under which services
    count their rejections; the text says what exactly was wrong."""

    def __init__(self, message: str, reason: str = "malformed"):
        super().__init__(message)
        self.reason = reason


class ConfigError(BinpickError):
    """A configuration file or override that cannot be used; the message says which and why."""
