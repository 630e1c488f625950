"""Compensation: commanded poses corrected through a calibrated model (IK or first order)."""

from ._compensate import (
    DEFAULT_SEED_Q,
    FIRST_ORDER_ITERATIONS,
    IK_DAMPING,
    IK_ITERATIONS,
    IK_MAX_STEP_RAD,
    IK_TOL,
    ORIENTATION_WEIGHT_M,
    STRATEGIES,
    compensate,
    ik_step,
    nearest_posture,
    seeded_ik,
    solve_ik,
    tool_down_pose,
    wrap_near,
)

__all__ = [
    "DEFAULT_SEED_Q",
    "FIRST_ORDER_ITERATIONS",
    "IK_DAMPING",
    "IK_ITERATIONS",
    "IK_MAX_STEP_RAD",
    "IK_TOL",
    "ORIENTATION_WEIGHT_M",
    "STRATEGIES",
    "compensate",
    "ik_step",
    "nearest_posture",
    "seeded_ik",
    "solve_ik",
    "tool_down_pose",
    "wrap_near",
]
