"""The simulated cell: a hidden true robot (drawn, factory-like or real), a measuring device, ISO 9283 metrics."""

from ._device import MeasuringDevice
from ._factory import (
    FACTORY_LINK_SIGMA_MM_DEG,
    chain_from_errors,
    draw_factory_like,
    frame_on_axis,
    link_errors,
)
from ._metrics import REFERENCE_FIT_POSES, RP_PER_SIGMA, iso9283, trimmed_mean
from ._payload import draw_payloads, payload_range
from ._truth import (
    DH_KINDS,
    FACTORY_FILES,
    PLACEMENT_SIGMA_M,
    PLACEMENT_SIGMA_RAD,
    TRUTH_KINDS,
    TrueRobot,
    default_truth,
    draw_offsets,
    draw_placement_errors,
    factory_chain,
    factory_like_truth,
    factory_truth,
    make_truth,
    placement_truth,
    truth_kinds,
)

__all__ = [
    "FACTORY_FILES",
    "FACTORY_LINK_SIGMA_MM_DEG",
    "MeasuringDevice",
    "REFERENCE_FIT_POSES",
    "RP_PER_SIGMA",
    "DH_KINDS",
    "PLACEMENT_SIGMA_M",
    "PLACEMENT_SIGMA_RAD",
    "TRUTH_KINDS",
    "default_truth",
    "placement_truth",
    "truth_kinds",
    "TrueRobot",
    "chain_from_errors",
    "draw_factory_like",
    "draw_offsets",
    "draw_placement_errors",
    "draw_payloads",
    "factory_chain",
    "factory_like_truth",
    "factory_truth",
    "frame_on_axis",
    "iso9283",
    "link_errors",
    "make_truth",
    "payload_range",
    "trimmed_mean",
]
