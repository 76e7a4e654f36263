"""Jerk-limited joint motion: ruckig trajectories, smooth superpositions on top, limit checks."""
from services.estimation.motion.excitation import SinusoidalExcitation
from services.estimation.motion.joint_motion import JointMotion, MotionSample
from services.estimation.motion.limits import JointLimits, limit_violations

__all__ = ["JointLimits", "JointMotion", "MotionSample", "SinusoidalExcitation", "limit_violations"]
