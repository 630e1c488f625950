"""The study's planned measurement: poses from :func:`study.planning.plan`, judged beside random.

With ``[plan] enabled``, the study measures ``[device] poses`` poses planned for its
targets (criterion, candidates from ``[plan]``; the study's seed) instead of random
feasible ones. To show what planning buys, the same number of random feasible poses is
measured too (its own noise stream) and calibrated with the same settings; the report's
``planning`` section gives, for both, the predicted σ at each target (the fit's own
covariance through the Jacobian, :func:`study.calibration.sigma_mm`) and the measured
static error there. The plan's first-order figures (nominal noise) are kept beside.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from study.calibration import sigma_mm
from study.kinematics import sample_feasible


def predicted_sigma_mm(result: Any, commands: dict) -> dict[str, float | None]:
    """The fit's predicted σ (mm) at each target's calibrated command (None: no covariance)."""
    out: dict[str, float | None] = {}
    for name, c in commands.items():
        if result.covariance is None:
            out[name] = None
            continue
        value = float(sigma_mm(result.model, result.x, result.covariance, c["calibrated"])[0])
        out[name] = value if np.isfinite(value) else None
    return out


def planned_poses(study: Any) -> tuple[np.ndarray, Any]:
    """The planned poses (N, 6) in measuring order, and the :class:`study.planning.Plan`."""
    from study.planning import plan

    config = study.config
    targets_m = {k: tuple(v * 1e-3 for v in xyz) for k, xyz in config.experiment.targets_mm.items()}
    result = plan(
        study.robot,
        config.device.poses,
        targets_m=targets_m,
        criterion=config.plan.criterion,
        model=config.calibration.model,
        candidates=config.plan.candidates,
        seed=config.seed,
        noise_m=config.device.noise_mm * 1e-3 if config.device.noise_mm > 0 else 2e-5,
    )
    return result.q, result


def random_baseline(study: Any, rng: np.random.Generator) -> tuple[Any, dict]:
    """Random feasible poses, as many as planned, measured and calibrated like the planned."""
    from study.measurements import Measurements

    q = sample_feasible(study.robot, study.config.device.poses, rng, study.checker)
    positions, _, _ = study.device.measure(study.truth.tool_pose(q), rng)
    measured = Measurements.from_arrays(q, positions, source="random feasible poses (simulated)")
    result = study.calibrate(measured, study.config.calibration.model)
    return result, study.compensated(result, study.config.experiment.strategy)


def planning_section(study: Any, plan_result: Any, result: Any, commands: dict) -> dict:
    """The report's ``planning`` section: planned and random, predicted σ and static error."""
    random_result, random_commands = random_baseline(study, study.rng["baseline"])
    methods = {
        name: {"targets_mm": values["targets_mm"], "sigma_mm": values["sigma_mm"]}
        for name, values in plan_result.methods.items()
    }
    return {
        "criterion": plan_result.criterion,
        "candidates": int(plan_result.candidates),
        "poses": int(len(plan_result.q)),
        "first_order": {
            "note": "the plan's figures: nominal robot, the configured noise, no data",
            "methods": methods,
        },
        "planned": {
            "predicted_sigma_mm": predicted_sigma_mm(result, commands),
            "static_error_mm": study._static_mm(commands),
            "noise_mm_estimated": result.noise_mm,
        },
        "random": {
            "predicted_sigma_mm": predicted_sigma_mm(random_result, random_commands),
            "static_error_mm": study._static_mm(random_commands),
            "noise_mm_estimated": random_result.noise_mm,
        },
    }
