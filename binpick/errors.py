"""Exceptions of the binpick core library."""


class BinpickError(Exception):
    """Base of binpick's own errors."""


class MalformedMessage(BinpickError):
    """A payload that does not decode into the message its key carries."""


class ConfigError(BinpickError):
    """A configuration file or override that cannot be used; the message says which and why."""
