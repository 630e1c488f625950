"""Planning the measurement: feasible poses chosen for the accuracy they buy at the targets."""

from ._criteria import (
    CRITERIA,
    PAPER_TARGETS_M,
    SERIAL_TARGET,
    DesignSpace,
    default_targets_q,
    plan_targets,
    reach_point,
)
from ._ga import GAResult, GASettings, run_ga
from ._greedy import costs_if_added, exchange, greedy, random_design
from ._loads import loaded_poses
from ._order import (
    distances,
    measuring_order,
    measuring_path_rad,
    nearest_neighbour,
    path_length,
    two_opt,
)
from ._plan import (
    CRITERION_LABELS,
    METHODS,
    Plan,
    criterion_key,
    non_dominated,
    plan,
    planning_model,
)
from ._read import plan_header, read_plan
from ._write import plan_csv, plan_summary, write_plan

__all__ = [
    "CRITERIA",
    "CRITERION_LABELS",
    "DesignSpace",
    "GAResult",
    "GASettings",
    "METHODS",
    "Plan",
    "PAPER_TARGETS_M",
    "SERIAL_TARGET",
    "costs_if_added",
    "criterion_key",
    "default_targets_q",
    "distances",
    "loaded_poses",
    "measuring_order",
    "measuring_path_rad",
    "nearest_neighbour",
    "non_dominated",
    "path_length",
    "plan",
    "plan_header",
    "plan_targets",
    "planning_model",
    "plan_csv",
    "plan_summary",
    "run_ga",
    "two_opt",
    "write_plan",
    "exchange",
    "greedy",
    "random_design",
    "reach_point",
    "read_plan",
]
