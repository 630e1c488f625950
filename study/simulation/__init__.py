"""The simulated cell: a hidden true robot, a measuring device, ISO 9283 metrics."""

from ._device import MeasuringDevice
from ._metrics import REFERENCE_FIT_POSES, RP_PER_SIGMA, iso9283, trimmed_mean
from ._truth import FACTORY_FILES, TrueRobot, draw_offsets, factory_truth, make_truth

__all__ = [
    "FACTORY_FILES",
    "MeasuringDevice",
    "REFERENCE_FIT_POSES",
    "RP_PER_SIGMA",
    "TrueRobot",
    "draw_offsets",
    "factory_truth",
    "iso9283",
    "make_truth",
    "trimmed_mean",
]
