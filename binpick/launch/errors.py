"""Exceptions of the launcher."""
from binpick.errors import BinpickError, ConfigError


class DeploymentError(ConfigError):
    """A deployment file that cannot be used; the message names the file, the entry and why."""


class LaunchError(BinpickError):
    """The deployment could not be brought up (a critical service never came alive)."""
