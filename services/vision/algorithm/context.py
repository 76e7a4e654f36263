"""What every hypothesis of one cell and gripper is evaluated with: the models, the parameters and the
sizes derived from them once (reach of the tool, size of the patch, the tool's symmetric turns, the
angle offsets of the orientation search)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from binpick.cell.gripper import GripperGeometry
from services.vision.algorithm.angles import angle_offsets
from services.vision.algorithm.cell_model import CellModel
from services.vision.algorithm.kernel import GraspType, kernel_radii_m
from services.vision.algorithm.params import VisionParams
from services.vision.algorithm.tool_outline import ToolOutline
from services.vision.algorithm.transform import symmetry_period_rad

PIXEL_PAD_M = 0.004  # the reach is grown by this too: a pixel's footprint at the bin's depth


@dataclass(frozen=True)
class GraspContext:
    cell: CellModel
    gripper: GripperGeometry
    params: VisionParams
    tool: ToolOutline  # the outline above the jaws that must stay clear of the scene
    period_rad: float  # the jaws' symmetry about z_G
    r_kernel_m: float  # outer radius of the kernel: the orientation window
    r_reach_m: float  # every footprint (margins grown) lies within this of the grasp centre
    r_patch_m: float  # the patch holds the tool for grasp centres up to centre_slack_m from the hypothesis
    tool_turns_rad: tuple[float, ...]  # the jaws' symmetric equivalents the tool may take
    fb_px_m: float  # focal length (px) times the projector baseline (m): Kinect shadow bounds
    projector_side: int  # +1: the projector lies along +x_C
    d_max_m: float  # deepest descent below the grasped surface (the palm stays above the part)
    contact_margin_m: float  # gap kept between a jaw and what it closes on / opens against
    clearance_m: float  # footprints grown on their outer and tangential sides (arm's landing error)
    offsets_rad: dict[bool, tuple[float, ...]]  # angle search offsets, keyed by "the region has no clear axis" ({}: no search)

    @property
    def outer(self) -> bool:
        return self.params.grasp is GraspType.OUTER

    @classmethod
    def build(cls, cell: CellModel, gripper: GripperGeometry, params: VisionParams, tool: ToolOutline | None = None) -> "GraspContext":
        """tool: default the cell's tool if it has one, else the paper's palm rectangle."""
        outer = params.grasp is GraspType.OUTER
        tool = tool or cell.tool or ToolOutline.palm_only(gripper)
        period = symmetry_period_rad(gripper.jaw_angles_deg)
        # every footprint lies within r_tool of the grasp centre (before the margins grow it)
        r_tool_m = max(tool.reach_m, gripper.outer_radius_max_m)
        grow = (params.clearance_margin_m if outer else 0.0) + PIXEL_PAD_M
        # the grasp centre (region centroid, then self-centred) lies within the orientation window,
        # up to r_kernel from the hypothesis; the patch holds the whole tool for centres up to
        # centre_slack of the hypothesis, a centre farther away is refused (footprint leaves the patch)
        r_reach_m = r_tool_m + grow
        half_turns = int(round(2.0 * np.pi / period))
        # the tool's outline need not share the jaws' symmetry (the IMU on one side); outer grasps
        # only: an inner grasp's tool pose is what the known-part pipeline plans its place motion
        # from, and is left as the paper has it
        turns = not tool.symmetric() and outer
        offsets = ({amb: angle_offsets(period, amb, params.angle_step_deg, params.angle_search_deg, params.fallback_angles)
                    for amb in (False, True)} if params.angle_search_deg > 0.0 else {})
        return cls(
            cell=cell, gripper=gripper, params=params, tool=tool, period_rad=period,
            r_kernel_m=kernel_radii_m(gripper, params.grasp)[1], r_reach_m=r_reach_m, r_patch_m=r_reach_m + params.centre_slack_m,
            tool_turns_rad=tuple(k * period for k in range(half_turns)) if turns else (0.0,),
            fb_px_m=cell.camera.fx * abs(params.projector_offset_x_m), projector_side=1 if params.projector_offset_x_m >= 0 else -1,
            d_max_m=gripper.finger_length_m - params.palm_margin_m,
            contact_margin_m=params.outer_contact_margin_m if outer else params.contact_margin_m,
            clearance_m=params.clearance_margin_m if outer else 0.0,
            offsets_rad=offsets,
        )
