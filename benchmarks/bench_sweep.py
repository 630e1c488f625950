"""A sweep of study runs: 1 worker against 2, and the same grid on a Dask LocalCluster.

The grid is ``configs/paper.toml`` with ``seed = [1, 2, ..., RUNS]``. To keep 100 runs
affordable each run is shrunk: ``compare_models = []`` (no second model), ``scene = false``
(no 3-D scene), no ``[camera]`` section (no pick-loop study), ``workspace_poses = 100``.
Everything else (50 poses, the complete model, ga+lm, the plots) is the paper's config.

1. ``study run CONFIG --workers 1`` then ``--workers 2`` (whole processes, one after the
   other, same machine); target: 2 workers at least 1.8x faster.
2. The same grid on Dask distributed: ``LocalCluster(n_workers=2, threads_per_worker=1)``
   mapping :func:`study.experiment.run_study` over it (cluster start-up timed apart); its
   reports are checked against the ``study run`` ones (same seed, same numbers). Skipped,
   with a note, when Dask is not installed (``pip install "dask[distributed]"``).

Usage:
    python benchmarks/bench_sweep.py [--runs 100] [--skip-dask]
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
ENVIRONMENT = dict(os.environ)  # the commands' environment: this process' as it started
TARGET_SPEEDUP = 1.8


def shrunk_config(runs: int) -> str:
    """configs/paper.toml as a sweep over ``runs`` seeds, each run shrunk (see the docstring)."""
    text = (ROOT / "configs" / "paper.toml").read_text(encoding="utf-8")
    text = text.split("\n[camera]")[0] + "\n"
    replacements = {
        r"(?m)^name = .*$": 'name = "sweep-bench"',
        r"(?m)^seed = .*$": "seed = [" + ", ".join(str(s) for s in range(1, runs + 1)) + "]",
        r"(?m)^compare_models = .*$": "compare_models = []",
        r"(?m)^scene = .*$": "scene = false",
        r"(?m)^workspace_poses = .*$": "workspace_poses = 100",
    }
    for pattern, value in replacements.items():
        text, count = re.subn(pattern, value, text)
        if count != 1:
            raise SystemExit(f"configs/paper.toml: expected one line matching {pattern!r}")
    return text


def study_run(config: Path, out: Path, workers: int) -> float:
    command = [
        sys.executable,
        "-m",
        "study",
        "run",
        str(config),
        "--workers",
        str(workers),
        "--out",
        str(out),
        "--force",
        "--quiet",
    ]
    start = time.perf_counter()
    done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, env=ENVIRONMENT)
    seconds = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(command)} failed ({done.returncode}):\n{done.stderr}")
    return seconds


def summary(out: Path) -> dict[str, dict]:
    with (out / "summary.csv").open(encoding="utf-8") as handle:
        return {row["seed"]: row for row in csv.DictReader(handle)}


def dask_sweep(config_path: Path, out: Path) -> dict:
    """The grid on a LocalCluster(n_workers=2, threads_per_worker=1): times and reports."""
    from dask.distributed import Client, LocalCluster

    from study.experiment import expand_grid, grid_label, load_config, run_study

    base = load_config(config_path)
    grid = expand_grid(base)
    paths = [out / grid_label(config, base) for config in grid]
    start = time.perf_counter()
    with (
        LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        Client(cluster) as client,
    ):
        started = time.perf_counter()
        futures = client.map(run_study, grid, paths, force=True, progress=False, pure=False)
        reports = client.gather(futures)
        mapped = time.perf_counter() - started
    total = time.perf_counter() - start
    return {
        "startup_s": started - start,
        "map_s": mapped,
        "total_s": total,
        "reports": {str(config.seed): report for config, report in zip(grid, reports, strict=True)},
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=100, help="seeds in the grid")
    parser.add_argument("--skip-dask", action="store_true")
    args = parser.parse_args(argv)

    blas = {k: v for k, v in os.environ.items() if k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")}
    print(
        f"{args.runs} study runs (configs/paper.toml shrunk: compare_models = [], scene = false, "
        f"no [camera], workspace_poses = 100); {os.cpu_count()} CPUs, load average "
        f"{os.getloadavg()[0]:.1f} at start; BLAS variables {blas or 'unset'}; "
        f"PYTHONPATH {os.environ.get('PYTHONPATH', 'unset')}"
    )
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
        tmp = Path(tmp)
        config = tmp / "sweep.toml"
        config.write_text(shrunk_config(args.runs), encoding="utf-8")
        one = study_run(config, tmp / "workers1", 1)
        print(f"study run --workers 1: {one:.1f} s ({one / args.runs:.2f} s per run)", flush=True)
        two = study_run(config, tmp / "workers2", 2)
        print(f"study run --workers 2: {two:.1f} s ({two / args.runs:.2f} s per run)", flush=True)
        first, second = summary(tmp / "workers1"), summary(tmp / "workers2")
        same = first == second
        print(f"summary.csv identical with 1 and 2 workers: {same}")
        speedup = one / two
        rows.append(
            (
                "study run, 2 workers vs 1",
                f"{speedup:.2f}x ({one:.1f} s -> {two:.1f} s)",
                f">= {TARGET_SPEEDUP}x",
                speedup >= TARGET_SPEEDUP and same,
            )
        )
        if args.skip_dask:
            print("Dask: skipped (--skip-dask)")
        else:
            try:
                import distributed  # noqa: F401
            except ImportError:
                print('Dask: not installed (pip install "dask[distributed]"); skipped')
            else:
                result = dask_sweep(config, tmp / "dask")
                agree = all(
                    abs(
                        float(first[seed]["calibrated_mean_mm"])
                        - report["summary"]["calibrated"]["mean_mm"]
                    )
                    < 1e-12
                    for seed, report in result["reports"].items()
                )
                print(
                    f"Dask LocalCluster(n_workers=2, threads_per_worker=1): start-up "
                    f"{result['startup_s']:.1f} s, map of run_study over {args.runs} configs "
                    f"{result['map_s']:.1f} s, in all {result['total_s']:.1f} s; "
                    f"reports agree with study run: {agree}"
                )
                rows.append(
                    (
                        "Dask LocalCluster, 2 workers",
                        f"{result['total_s']:.1f} s ({one / result['total_s']:.2f}x 1 worker)",
                        "runs",
                        agree,
                    )
                )
                (tmp / "dask.json").write_text(
                    json.dumps({k: v for k, v in result.items() if k != "reports"})
                )
    print(f"load average at the end {os.getloadavg()[0]:.1f}")
    print(f"\n{'figure':<34} {'measured':<36} {'target':<10} met")
    for name, value, target, met in rows:
        print(f"{name:<34} {value:<36} {target:<10} {'yes' if met else 'NO'}")


if __name__ == "__main__":
    main()
