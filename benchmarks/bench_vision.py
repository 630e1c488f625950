"""What limits the pick loop: a sweep over pixel noise and hand-eye grid size.

    python benchmarks/bench_vision.py [--seed 1]

One calibration of the paper's cell (configs/paper.toml), then the vision chain of
`study run` (hand-eye homography from a k×k grid, then picks at A, B and random points)
for each pixel noise and grid size, conventional and calibrated. Also with a perfect
robot model (the true robot known), which isolates the camera's own share.
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from study.experiment import Study, load_config
from study.vision import vision_section


class _Known:
    """A 'calibration' that is the true robot itself (for the camera-only floor)."""

    def __init__(self, result, x):
        self.model, self.x = result.model, x


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    base = load_config()
    base = dataclasses.replace(base, seed=args.seed)
    study = Study(base, progress=False)
    measured, exact, _ = study.measure()
    result = study.calibrate(measured, base.calibration.model)
    q_ref = study.robot.sample_configurations(400, np.random.default_rng(5))
    from study.calibration import fit_subspace

    x_true = fit_subspace(
        result.model,
        q_ref,
        study.truth.tool_position(q_ref),
        result.identified,
        np.full(result.model.n, 1e-3),
    )
    print(
        f"{'sigma px':>9}{'grid':>6}  {'conv mean':>10}{'cal mean':>10}{'known mean':>11}{'cal max':>9}  {'H back-proj conv / cal mm':>26}"
    )
    for sigma in (0.0, 0.05, 0.1, 0.2, 0.5):
        for grid in (3, 5, 9):
            camera = dict(base.camera, sigma_px=sigma, grid=grid)
            row = {}
            for label, calibration in (("cal", result), ("known", _Known(result, x_true))):
                study.config = dataclasses.replace(base, camera=camera)
                study.rng["vision"] = np.random.default_rng(args.seed + 17)
                row[label] = vision_section(study, calibration)
            cal, known = row["cal"]["summary"], row["known"]["summary"]
            h = row["cal"]["homography"]
            print(
                f"{sigma:>9.2f}{grid:>6}  {cal['conventional']['mean_mm']:>10.3f}{cal['calibrated']['mean_mm']:>10.3f}"
                f"{known['calibrated']['mean_mm']:>11.3f}{cal['calibrated']['max_mm']:>9.3f}"
                f"  {h['conventional']['back_projection_rms_mm']:>12.3f} / {h['calibrated']['back_projection_rms_mm']:.3f}",
                flush=True,
            )


if __name__ == "__main__":
    main()
