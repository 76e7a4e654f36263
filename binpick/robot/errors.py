"""Exceptions of the binpick.robot package."""

from __future__ import annotations


class RobotKinematicsError(ValueError):
    """Base class: a pose or joint vector the arm cannot take."""


class UnreachablePose(RobotKinematicsError):
    """No joint vector puts the flange at the requested pose (out of reach, or inside the arm's
    unreachable core); the message says which check failed and by how much."""


class JointLimitViolation(RobotKinematicsError):
    """The pose is reachable geometrically, or a joint vector was given, but every solution leaves a
    joint's range; the message names the joint(s), values and limits."""
