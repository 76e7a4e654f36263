"""Exceptions of the emulator package (for misuse of its API; bad commands never raise)."""


class SimError(Exception):
    """Base class of emulator errors."""


class SceneError(SimError):
    """A scene or pile could not be built."""
