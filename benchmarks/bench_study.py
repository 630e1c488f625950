"""The paper's experiment over several true robots and seeds, and the wall time of `study run`.

    python benchmarks/bench_study.py [--seeds 1 2 3]

Prints, for the factory-like truth (drawn from each seed; the default) and each real UR5
factory calibration (from $STUDY_SHARED_DATA or ../shared/data) as the hidden true robot
and each seed,
Table 1's calibrated and conventional mean / max (mm), the calibrated model's static
error at A and B, the paper's D-H model's static error on the same data, the pick
loop's error at the targets, and the wall time of the whole `study run` command
(imports included) on configs/paper.toml.
"""

from __future__ import annotations

import argparse
import dataclasses
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from study.experiment import Study, load_config

TRUTHS = ("factory-like", "factory:tungkw", "factory:foodbanana", "factory:calibconf")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    args = parser.parse_args()
    base = load_config()
    print(
        f"{'truth':<20}{'seed':>5} {'cal mean':>9}{'cal max':>8} {'conv mean':>10}{'conv max':>9}"
        f" {'static A/B (complete)':>22} {'static A/B (dh)':>16} {'pick cal/conv':>14}"
    )
    for truth in TRUTHS:
        for seed in args.seeds:
            config = dataclasses.replace(
                base,
                seed=seed,
                truth=dataclasses.replace(base.truth, spec=truth),
                experiment=dataclasses.replace(base.experiment, scene=False),
            )
            report, _ = Study(config, progress=False).run()
            s, budget = report["summary"], report["error_budget"]["static_error_mm"]
            dh = report["model_comparison"]["dh"]["static_error_mm"]
            vision = report["vision"]["summary"]
            print(
                f"{truth:<20}{seed:>5} {s['calibrated']['mean_mm']:>9.3f}{s['calibrated']['max_mm']:>8.3f}"
                f" {s['conventional']['mean_mm']:>10.3f}{s['conventional']['max_mm']:>9.3f}"
                f" {budget['A']:>10.4f} / {budget['B']:<9.4f} {dh['A']:>7.3f} / {dh['B']:<6.3f}"
                f" {vision['calibrated']['targets_mean_mm']:>6.3f} / {vision['conventional']['targets_mean_mm']:.3f}",
                flush=True,
            )
    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "study", "run", "--out", str(Path(folder) / "run"), "--quiet"],
            check=True,
            capture_output=True,
        )
        print(
            f"\n`study run` (configs/paper.toml, imports included): {time.perf_counter() - start:.2f} s (target: 30 s)"
        )


if __name__ == "__main__":
    main()
