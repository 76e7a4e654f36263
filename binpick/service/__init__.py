"""The frame every service process runs in."""
from binpick.service.frame import ServiceFrame, add_common_args, settings_from_args, setup_logging
from binpick.service.stats import LatencyTracker, Stats

__all__ = ["LatencyTracker", "ServiceFrame", "Stats", "add_common_args", "settings_from_args", "setup_logging"]
