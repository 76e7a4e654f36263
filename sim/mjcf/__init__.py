"""MJCF generation for the work cell, in code, from the shared cell, robot and gripper parameters."""
