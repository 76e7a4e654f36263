"""Reject reasons that vision puts in a hypothesis and the controller acts on (the rest are for
people): one owner for the text on both sides of the link."""

# inner grasp: the part's face around the hole leans more than inner_surface_tilt_max_deg (a rod
# lying tilted on others: the known-part program pushes it flat); followed by " (N deg)"
TILTED_FACE = "part around the hole tilted"
