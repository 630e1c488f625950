"""Re-measure the link errors of the real UR5 factory calibrations (the factory-like truth).

    python benchmarks/factory_errors.py [--draws 2000]

Reads the three real UR5 calibrations (``$STUDY_SHARED_DATA`` or ``../shared/data``),
expresses each as gauge-fixed link errors against the nominal UR5 (see
``study.simulation._factory``), prints them, their RMS over the three robots (the
constants ``FACTORY_LINK_SIGMA_MM_DEG`` of the package) and the largest difference from
those constants; then, for the real robots and for ``--draws`` factory-like truths, the
angles between the parallel axes 2-3 and 3-4 (mrad) and the nominal model's miss over
500 random configurations (mean and max, mm).
"""

from __future__ import annotations

import argparse

import numpy as np

from study import load_robot
from study.simulation import (
    FACTORY_FILES,
    FACTORY_LINK_SIGMA_MM_DEG,
    draw_factory_like,
    factory_chain,
    link_errors,
)

ROWS = ("link 1", "link 2", "link 3", "link 4", "link 5", "link 6", "tool")
COLUMNS = ("x mm", "y mm", "z mm", "rx deg", "ry deg", "rz deg")


def _table(title: str, values: np.ndarray) -> None:
    """Print a (7, 6) table of link errors."""
    print(title)
    print(f"{'':<8}" + "".join(f"{c:>10}" for c in COLUMNS))
    for name, row in zip(ROWS, values, strict=True):
        print(f"{name:<8}" + "".join(f"{v:>10.4f}" for v in row))


def _parallelism_and_miss(robot, links, tool, q) -> tuple[float, float, float, float]:
    """Axis angles 2-3 and 3-4 (mrad) and the nominal model's mean / max miss (mm)."""
    frames, pose = [], np.eye(4)
    for link in links:
        pose = pose @ link
        frames.append(pose)
    angle = [
        np.arccos(np.clip(frames[i][:3, 2] @ frames[i + 1][:3, 2], -1, 1)) * 1e3 for i in (1, 2)
    ]
    model = robot.model_with_links(links, tool)
    miss = np.linalg.norm(robot.tool_position(q, model=model) - robot.tool_position(q), axis=1)
    return angle[0], angle[1], miss.mean() * 1e3, miss.max() * 1e3


def main() -> None:
    """Measure and print."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--draws", type=int, default=200)
    args = parser.parse_args()
    robot = load_robot("ur5")
    q = robot.sample_configurations(500, np.random.default_rng(0))
    errors, summary = [], []
    for name in FACTORY_FILES:
        links, tool, _ = factory_chain(robot, name)
        errors.append(link_errors(robot, links, tool))
        _table(f"{name}: link errors", errors[-1])
        summary.append((name, *_parallelism_and_miss(robot, links, tool, q)))
    rms = np.sqrt(np.mean(np.square(errors), axis=0))
    _table("RMS over the three robots (FACTORY_LINK_SIGMA_MM_DEG)", rms)
    gap = np.abs(np.round(rms, 4) - FACTORY_LINK_SIGMA_MM_DEG).max()
    print(f"largest difference from the package's constants: {gap:.1e}")
    rng = np.random.default_rng(0)
    drawn = np.array(
        [_parallelism_and_miss(robot, *draw_factory_like(robot, rng), q) for _ in range(args.draws)]
    )
    print(
        f"\n{'truth':<24}{'axes 2-3 mrad':>14}{'axes 3-4 mrad':>14}{'miss mean':>10}{'miss max':>10}"
    )
    for name, *values in summary:
        print(
            f"{name:<24}"
            + "".join(f"{v:>14.2f}" for v in values[:2])
            + "".join(f"{v:>10.2f}" for v in values[2:])
        )
    for label, stat in (
        ("drawn, median", np.median),
        ("drawn, 10 %", lambda a, axis: np.percentile(a, 10, axis=axis)),
        ("drawn, 90 %", lambda a, axis: np.percentile(a, 90, axis=axis)),
    ):
        values = stat(drawn, axis=0)
        print(
            f"{label:<24}"
            + "".join(f"{v:>14.2f}" for v in values[:2])
            + "".join(f"{v:>10.2f}" for v in values[2:])
        )


if __name__ == "__main__":
    main()
