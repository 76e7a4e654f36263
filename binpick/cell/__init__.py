"""Work-cell geometry the services are told about (gripper, later bin and markers)."""

from binpick.cell.gripper import GripperGeometry, load_gripper

__all__ = ["GripperGeometry", "load_gripper"]
