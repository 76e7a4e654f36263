"""``binpick bench kinematics``: per-call time of the arm kinematics and the load model.

What the 2 ms control loop and the estimator call every cycle: forward kinematics, the Jacobian,
the tool-frame motion for the load model, the data matrix V, and (less often) inverse kinematics;
and what deflection compensation adds to them: gravity torques, motor angles from link angles (one
gravity evaluation, what an IK call adds) and link angles from motor angles (three, what a pose adds).
Prints median, p99 and max per call in microseconds and writes them to a JSON file.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from binpick.dynamics.load_model import data_matrix
from binpick.robot import RX60, forward_kinematics, geometric_jacobian, gravity_torques, link_angles, motor_angles, tool_motion
from bench._microbench import report, time_calls
from binpick.robot.inverse import inverse_kinematics




def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="binpick bench kinematics", description=__doc__)
    parser.add_argument("--calls", type=int, default=5000, help="calls per function (default 5000)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random joint states")
    parser.add_argument(
        "--out", default="out/bench_kinematics.json", help="JSON file to write the figures to"
    )
    args = parser.parse_args(argv)

    rng = np.random.default_rng(args.seed)
    n = args.calls
    q = rng.uniform(RX60.lower, RX60.upper, size=(n, 6))
    qd = rng.normal(scale=1.0, size=(n, 6))
    qdd = rng.normal(scale=5.0, size=(n, 6))
    X_FT = np.eye(4)
    X_FT[:3, 3] = [0.0, 0.0, 0.04]  # a sensor frame 40 mm beyond the flange
    poses = [forward_kinematics(qi) for qi in q]
    a, g, w, al = (rng.normal(size=(n, 3)) for _ in range(4))
    phi_tool_F = np.array([0.9, 0.0, 0.002, 0.06])  # about the cell's gripper: 0.9 kg, 67 mm out
    V_buf = np.empty((6, 10))
    X_buf = np.empty((4, 4))

    results = {
        "forward_kinematics": time_calls(lambda x: forward_kinematics(x, out=X_buf), [(x,) for x in q]),
        "geometric_jacobian": time_calls(geometric_jacobian, [(x,) for x in q]),
        "geometric_jacobian_tool": time_calls(
            lambda x: geometric_jacobian(x, X_FT=X_FT), [(x,) for x in q]
        ),
        "tool_motion": time_calls(
            lambda x, y, z: tool_motion(x, y, z, X_FT=X_FT), list(zip(q, qd, qdd))
        ),
        "data_matrix": time_calls(
            lambda *s: data_matrix(*s, out=V_buf), list(zip(a, g, w, al))
        ),
        "inverse_kinematics": time_calls(
            lambda X, s: inverse_kinematics(X, q_seed=s), list(zip(poses, q))
        ),
        "gravity_torques": time_calls(lambda x: gravity_torques(x, RX60, phi_tool_F), [(x,) for x in q]),
        "motor_angles": time_calls(lambda x: motor_angles(x, RX60, phi_tool_F), [(x,) for x in q]),
        "link_angles": time_calls(lambda x: link_angles(x, RX60, phi_tool_F), [(x,) for x in q]),
    }
    return report("kinematics", args.seed, results, args.out, label="function")


if __name__ == "__main__":
    raise SystemExit(main())
