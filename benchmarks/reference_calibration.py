"""The reference calibration the speed figures are measured against (issue #9).

A straightforward fit: the 24 D-H offsets applied to the joint placements
(``robot.model_with_offsets``), Pinocchio FK in a Python loop, a finite-difference
Jacobian, ``scipy.optimize.least_squares`` over all 24 offsets.

    python benchmarks/reference_calibration.py MEASUREMENTS.csv

``bench_cli.py`` runs it as its own process (imports included); ``bench_identify.py``
calls :func:`reference_fit` in its process.
"""

import sys

import numpy as np
import pinocchio as pin
import scipy.optimize

from study import DHOffsets, load_robot


def reference_fit(robot, q: np.ndarray, measured: np.ndarray):
    """Fit the 24 offsets to measured tool points (N, 3), m: ``(result, positions_of)``."""
    world_in_base = np.linalg.inv(robot.base_in_world)
    frame = robot.tool_frame_id

    def positions(x):
        model = robot.model_with_offsets(DHOffsets.from_vector(x))
        data = model.createData()
        out = np.empty((len(q), 3))
        for n, qn in enumerate(q):
            pin.forwardKinematics(model, data, qn)
            out[n] = pin.updateFramePlacement(model, data, frame).translation
        return out @ world_in_base[:3, :3].T + world_in_base[:3, 3]

    result = scipy.optimize.least_squares(
        lambda x: (positions(x) - measured).ravel(), np.zeros(24), x_scale="jac"
    )
    return result, positions


if __name__ == "__main__":
    robot = load_robot("ur5")
    data = np.loadtxt(sys.argv[1], delimiter=",", skiprows=1)
    q, measured = data[:, :6], data[:, 6:9]
    result, positions = reference_fit(robot, q, measured)
    rms = np.sqrt(np.mean(np.sum((positions(result.x) - measured) ** 2, axis=1))) * 1e3
    print(f"reference: {len(q)} poses, {result.nfev} evaluations, training RMS {rms:.4f} mm")
