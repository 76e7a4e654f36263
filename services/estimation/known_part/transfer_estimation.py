"""One grasp's estimation, cycle by cycle, without the controller: SensorFrames in, the published
estimate, the stop rule's decision and (in the cycle it fires) the grasp pose out.

The known-part program runs it inside the transfer motion; the MCAP replay test feeds it the
recorded frames; both therefore run the same code on the same frames.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from binpick.cell.cell import CellDescription
from binpick.dynamics.load_model import transform_phi
from binpick.geometry.transforms import inv_X
from binpick.robot import RX60, ArmParameters
from services.estimation.grasp import NoFeasibleHypothesisError, PartDescription
from services.estimation.inertial import ReferenceFeatures, StopRule
from services.estimation.sensor_frame import SensorFrame
from services.estimation.setpoint import InertialEstimateOut

from .gripper_calibration import GripperCalibration
from .grasp_pose import GraspPoseChoice, bore_sides, choose_grasp_pose
from .online_estimator import OnlineInertialEstimator


@dataclass
class CycleResult:
    """What one estimation cycle gives: the estimate to publish (None while the filter settles or
    before the data determine phi), whether the rule fired now, the grasp pose if it did, and a note
    (e.g. why a firing was not taken)."""

    inertial: InertialEstimateOut | None = None
    fired_now: bool = False
    choice: GraspPoseChoice | None = None
    note: str = ""


class TransferEstimation:
    """``begin_approach`` / ``approach_cycle`` (gripper alone, moving: the online gripper
    calibration of :mod:`.gripper_calibration`) -> ``add_rest`` (gripper alone, still) -> ``start``
    (part held) -> ``cycle`` every control cycle. Without the approach the nominal gripper is used.

    Args:
        cell: nominal cell (X_FS, X_SI, X_SG, the gripper's phi).
        part: the known part's CAD description.
        reference: f_Q and Sigma_fQ of the stop rule.
        threshold: J_KL threshold.
        grasp_depth_m: jaw tips below the part's top face at the grasp (the nominal grasp's depth).
        min_cycles: cycles before the rule may fire.
        switch: False: never report a firing (dedicated estimation runs).
        refine: refine the chosen hypothesis by the inner grasp's constrained fit.
        use_gap: set an inner grasp from the centre of mass and the jaw gap (:mod:`.inner_grasp_gap`).
    """

    def __init__(self, cell: CellDescription, part: PartDescription, reference: ReferenceFeatures, threshold: float,
                 grasp_depth_m: float, min_cycles: int = 0, switch: bool = True, params: ArmParameters = RX60,
                 dt_s: float = 0.002, refine: bool = True, use_gap: bool = True):
        self.cell, self.part, self.refine = cell, part, refine
        self.bore_sides = bore_sides(part.name) if use_gap else None
        self.reference, self.threshold, self.min_cycles, self.switch = reference, threshold, min_cycles, switch
        self.X_GS = inv_X(cell.X_SG)
        self.estimator = OnlineInertialEstimator(cell, params, dt_s=dt_s)
        self.calibration = GripperCalibration(cell, params, dt_s=dt_s)
        self._calibrating = False
        X_GO = np.eye(4)
        X_GO[2, 3] = 0.5 * part.thickness_m - grasp_depth_m  # the big bore on the TCP axis, yaw 0
        self.phi_obj_nominal_S = transform_phi(part.phi_O, cell.X_SG @ X_GO)
        self.rule = StopRule(reference, threshold, min_updates=min_cycles)
        self.cycle_index = 0
        self.estimation_step = 0

    def reset(self) -> None:
        self.estimator.reset()
        self._calibrating = False

    def begin_approach(self, frame: SensorFrame) -> None:
        """The gripper alone starts its approach: begin the online gripper calibration."""
        self.calibration.start(frame)
        self._calibrating = True

    def approach_cycle(self, frame: SensorFrame) -> bool:
        """One cycle of the gripper alone (approach, settling, rest); returns False (an abort hook)."""
        if self._calibrating:
            self.calibration.update(frame)
        return False

    def add_rest(self, frame: SensorFrame) -> None:
        self.estimator.add_rest(frame)
        self.approach_cycle(frame)

    def start(self, frame: SensorFrame) -> None:
        cal = self.calibration.result() if self._calibrating else None
        self._calibrating = False
        self.gripper_calibration = cal
        self.estimator.start(frame, self.phi_obj_nominal_S, cal)
        self.rule = StopRule(self.reference, self.threshold, min_updates=self.min_cycles)
        self.cycle_index = 0
        self.estimation_step = 0

    def cycle(self, frame: SensorFrame) -> CycleResult:
        e = self.estimator.update(frame)
        self.cycle_index += 1
        if e is None:
            return CycleResult()
        d = self.rule.update(e.phi, e.covariance, cycle=self.cycle_index)
        out = CycleResult(InertialEstimateOut(e.phi, e.covariance, d.f_mean, d.f_cov, d.skld, e.samples, self.estimation_step,
                                              phi_raw=e.phi_raw, projected=e.projected))
        if not (d.fired_now and self.switch):
            return out
        try:
            out.choice = choose_grasp_pose(e.phi, e.covariance if self.refine else None, self.part, self.X_GS, self.cell.gripper.geometry,
                                           float(frame.gripper_width_m), d.skld, bore_sides=self.bore_sides)
            out.fired_now = True
        except NoFeasibleHypothesisError as err:
            out.note = f"{err}; estimating on"
            self.rule.reset()
        return out
