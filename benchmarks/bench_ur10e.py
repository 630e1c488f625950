"""The real UR10e file: which model 23 poses support, judged on rows the fit never saw.

    python benchmarks/bench_ur10e.py [--splits 20] [--repeats 1]

``shared/data/figaroh_ur10e_calibration.csv`` (23 poses of a marker, camera at an unknown
pose; read with ``configs/mappings/figaroh_ur10e.toml``). For each split seed 0 ..
``splits - 1``: :func:`study.calibration.holdout_check` splits the rows 16 / 7
(``split_rows(23, 7/23, seed)``), chooses a model by 5-fold CV on the 16 training rows
(one-standard-error rule; ``--repeats`` fold assignments), fits every candidate on the 16
rows and judges it on the 7. Printed: per candidate the mean training and held-out RMS
over the splits (median in brackets), its 5-fold CV RMS and leave-one-out RMS on all 23
rows, and for the chosen model how often it meets 4.0 mm held out. Least squares only
(``FAST_SETTINGS``: ``lm``, linear loss). The bar (``shared/notes/methods.md``): FIGAROH's
frame + marker fit, 4.1 mm held out.
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

from tqdm import tqdm

from study import load_robot
from study.calibration import FAST_SETTINGS, holdout_check, kfold_residuals
from study.measurements import read_measurements
from study.models import CANDIDATES
from study.resources import data_dir

BAR_MM = 4.0
FIGAROH_MM = 4.1


def mean_median(values: list[float]) -> str:
    return f"{statistics.fmean(values):.2f} ({statistics.median(values):.2f})"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--splits", type=int, default=20, help="split seeds 0 .. splits - 1")
    parser.add_argument("--repeats", type=int, default=1, help="CV fold assignments averaged")
    args = parser.parse_args(argv)

    path = (data_dir() or Path("../shared/data")) / "figaroh_ur10e_calibration.csv"
    if not path.is_file():
        sys.exit(f"{path}: not in this checkout (the UR10e file of shared/data)")
    robot = load_robot("ur10e")
    data = read_measurements(path, mapping="figaroh_ur10e", robot=robot, frame="device")
    names = list(CANDIDATES)
    per = {name: {"train": [], "held": [], "fitted": []} for name in names}
    chosen = []
    for seed in tqdm(range(args.splits), desc="splits", unit="split"):
        check = holdout_check(robot, data, seed=seed, repeats=args.repeats)
        chosen.append(check)
        for name in names:
            row = check["candidates"][name]
            if "failed" not in row:
                per[name]["train"].append(row["train_rms_mm"])
                per[name]["held"].append(row["holdout_rms_mm"])
                per[name]["fitted"].append(row["n_fitted"])
    whole = {}
    for name in tqdm(names, desc="CV on 23 rows", unit="model"):
        factory = CANDIDATES[name]
        whole[name] = (
            kfold_residuals(robot, data, FAST_SETTINGS, factory, k=5, seed=0)["rms_mm"],
            kfold_residuals(robot, data, FAST_SETTINGS, factory, k=len(data), seed=0)["rms_mm"],
        )

    print(
        f"\n{path.name}: {len(data)} rows; {args.splits} splits 16 / 7; CV repeats {args.repeats}"
    )
    header = (
        f"{'model':<22} {'fitted':>7} {'train RMS, 16 rows':>20} {'held-out RMS, 7 rows':>22} "
        f"{'5-fold CV, 23':>14} {'leave-one-out, 23':>18}"
    )
    print(header + "\n" + "-" * len(header))
    for name in names:
        p = per[name]
        fitted = statistics.median(p["fitted"]) if p["fitted"] else float("nan")
        print(
            f"{name:<22} {fitted:>7g} {mean_median(p['train']):>20} {mean_median(p['held']):>22} "
            f"{whole[name][0]:>14.2f} {whole[name][1]:>18.2f}"
        )
    held = [c["holdout_rms_mm"] for c in chosen]
    train = [c["train_rms_mm"] for c in chosen]
    picks = [c["chosen"] for c in chosen]
    common = max(set(picks), key=picks.count)
    print(
        f"{'chosen by CV':<22} {common + ' ' + str(picks.count(common)) + '/' + str(len(picks)):>7} "
        f"{mean_median(train):>20} {mean_median(held):>22}"
    )
    met = sum(h <= BAR_MM for h in held)
    alone = sum(h <= BAR_MM for h in per["frame+tool"]["held"])
    print(
        f"\nchosen model meets {BAR_MM} mm held out in {met} of {len(held)} splits "
        f"(frame+tool alone: {alone}); FIGAROH's frame + marker fit: {FIGAROH_MM} mm"
    )
    for c in chosen:
        print(
            f"  seed {c['seed']:>2}: chosen {c['chosen']:<18} held out {c['holdout_rms_mm']:.2f} mm, "
            f"train {c['train_rms_mm']:.2f} mm; rows {c['holdout_rows']}"
        )


if __name__ == "__main__":
    main()
