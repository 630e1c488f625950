"""The paper's experiment: the study config, one study run, sweeps."""

from ._config import (
    PAPER_TARGETS_MM,
    SECTIONS,
    CalibrationSection,
    DeviceSection,
    ExperimentSection,
    GASection,
    PlanSection,
    StudyConfig,
    TruthSection,
    expand_grid,
    grid_label,
    load_config,
    parse_config,
    resolve_config_path,
    sweep_keys,
)
from ._study import PAPER_TABLE1, Study, calibration_settings, write_study
from ._sweep import SUMMARY_FIELDS, run_one, run_study, run_sweep

__all__ = [
    "CalibrationSection",
    "DeviceSection",
    "ExperimentSection",
    "GASection",
    "PAPER_TABLE1",
    "PAPER_TARGETS_MM",
    "PlanSection",
    "SECTIONS",
    "SUMMARY_FIELDS",
    "Study",
    "StudyConfig",
    "TruthSection",
    "calibration_settings",
    "expand_grid",
    "grid_label",
    "load_config",
    "parse_config",
    "resolve_config_path",
    "run_one",
    "run_study",
    "run_sweep",
    "sweep_keys",
    "write_study",
]
