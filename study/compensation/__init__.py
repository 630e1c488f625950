"""Compensation: commanded poses corrected through a calibrated model (IK or first order)."""

from ._compensate import (
    DEFAULT_SEED_Q,
    FIRST_ORDER_ITERATIONS,
    IK_DAMPING,
    IK_ITERATIONS,
    IK_TOL,
    STRATEGIES,
    compensate,
    solve_ik,
    tool_down_pose,
)

__all__ = [
    "DEFAULT_SEED_Q",
    "FIRST_ORDER_ITERATIONS",
    "IK_DAMPING",
    "IK_ITERATIONS",
    "IK_TOL",
    "STRATEGIES",
    "compensate",
    "solve_ik",
    "tool_down_pose",
]
