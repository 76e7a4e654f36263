"""Known parts (paper Sec. III): online inertial estimation per grasp, grasp pose at the switch, excitation choice."""
