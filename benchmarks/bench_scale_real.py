"""``study calibrate --model auto`` at real-data scale: time per candidate and per row.

Each case is one whole ``study calibrate`` process (imports, reading, the choice among
the candidates, the final fit, the report), timed from outside: wall time and the CPU
time of the child (user + system; on a shared machine the wall time also counts the
other processes' share of the cores). The simulated cells are a serial arm from its
URDF (``--robot``, default the Unitree Z1: its URDF has inertias, so ``auto`` weighs the
compliant candidates too), ``study simulate --noise-mm 0.05 --seed 0`` at 1 000, 3 000
and 12 000 rows. The real case is the UR10 of Landgraf et al., series C (2 773 rows), read
through its mapping ``landgraf_ur10`` with ``--robot ur10``; it is skipped, with a note,
where the data file or the mapping is missing. ``--ur10-robot FILE`` times the same file
and mapping with another robot file too (e.g. the UR10 as a ``[chain]`` from its URDF);
with ``--ur10-csv`` it times a converted CSV (q1..q6 rad, x, y, z m) instead.
``--choice`` passes ``--model-choice`` (default: none, the CLI's default rule).

Targets (issue 22, whole process, the 2-core machine): the UR10 case at most 15 s (54 s
before), 12 000 simulated rows at most 60 s.

Usage:
    python benchmarks/bench_scale_real.py [--rows 1000 3000 12000] [--robot z1]
        [--repo PATH] [--ur10-csv FILE --ur10-robot FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
ROWS = (1000, 3000, 12000)
#: Measured before the batched Jacobians, gravity and MAP fit (commit f5bd48d, this
#: machine): wall seconds of the whole process, and (CPU seconds) where taken; the z1
#: rows before one set of folds, one-step σ_new folds and the cached maps (commit
#: 1615828, this script, load 4-6 on the 2 shared cores).
BEFORE_S = {
    "ur10 series C": "54 (issue); 66 wall / 49 CPU under load (profiled)",
    "z1 simulated 1000": "19.8 wall / 13.5 CPU",
    "z1 simulated 12000": "109.2 wall / 81.4 CPU",
}
UR10_DATA = "landgraf_ur10_leica_series_c_random_poses.csv"
#: ``--model-choice`` and its value, or nothing (set from the command line).
CHOICE: tuple[str, ...] = ()


def _study(repo: Path, *args: str) -> tuple[float, float, subprocess.CompletedProcess]:
    """Run ``python -m study ARGS`` in ``repo``: (wall s, child CPU s, the process)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "study", *args],
        cwd=repo,
        env=dict(os.environ),
        capture_output=True,
        text=True,
    )
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if done.returncode:
        raise SystemExit(f"study {' '.join(args)} failed:\n{done.stderr}")
    return wall, cpu, done


def _auto(repo: Path, out: Path, *args: str) -> dict:
    """Time ``study calibrate --model auto`` with these arguments; the figures of one row."""
    wall, cpu, _ = _study(
        repo,
        "calibrate",
        *args,
        "--measurement-frame",
        "unknown",
        "--tool-point",
        "unknown",
        "--model",
        "auto",
        "--seed",
        "1",
        "--out",
        str(out),
        "--quiet",
        "--force",
        *CHOICE,
    )
    report = json.loads((out / "report.json").read_text())
    rows = report["measurements"].get("rows") if isinstance(report["measurements"], dict) else None
    candidates = len(report["model_choice"]["table"])
    return {
        "wall_s": wall,
        "cpu_s": cpu,
        "candidates": candidates,
        "chosen": report["model_choice"]["chosen"],
        "rows": rows,
    }


def _line(label: str, rows: int, figures: dict) -> str:
    per_candidate = figures["wall_s"] / figures["candidates"]
    per_row_ms = 1e3 * figures["wall_s"] / rows
    return (
        f"{label:<22} {rows:>6} {figures['wall_s']:>8.1f} {figures['cpu_s']:>7.1f} "
        f"{figures['candidates']:>4} {per_candidate:>9.2f} {per_row_ms:>8.2f}  {figures['chosen']}"
    )


def _ur10_cases(args: argparse.Namespace, repo: Path, folder: Path) -> list[str]:
    lines = []
    sys.path.insert(0, str(repo))
    from study import resources

    mapping = resources.mappings_dir() / "landgraf_ur10.toml"
    folder_of_data = resources.data_dir()  # None: no data folder (the note below says so)
    data = Path(UR10_DATA) if folder_of_data is None else folder_of_data / UR10_DATA
    if data.is_file() and mapping.is_file():
        figures = _auto(repo, folder / "ur10", "--robot", "ur10", "--measurements", str(data),
                        "--mapping", "landgraf_ur10")  # fmt: skip
        lines.append(_line("ur10 series C", 2773, figures))
    else:
        missing = "the mapping landgraf_ur10" if data.is_file() else f"{UR10_DATA}"
        lines.append(f"{'ur10 series C':<22} skipped: {missing} not found")
    if args.ur10_robot and not args.ur10_csv and data.is_file():
        figures = _auto(repo, folder / "ur10chain", "--robot", args.ur10_robot, "--measurements",
                        str(data), "--mapping", "landgraf_ur10")  # fmt: skip
        lines.append(_line(f"ur10 C ({Path(args.ur10_robot).stem})", 2773, figures))
    if args.ur10_csv:
        robot = args.ur10_robot or "ur10"
        figures = _auto(repo, folder / "ur10csv", "--robot", robot, "--measurements", args.ur10_csv)
        lines.append(_line(f"ur10 csv ({Path(robot).stem})", 2773, figures))
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", type=int, nargs="+", default=list(ROWS))
    parser.add_argument("--robot", default="z1")
    parser.add_argument("--repo", type=Path, default=REPO, help="the checkout to time")
    parser.add_argument("--ur10-csv", help="the series C rows as q1..q6,x,y,z (rad, m)")
    parser.add_argument("--ur10-robot", help="another robot file for the UR10 data (or --ur10-csv)")
    parser.add_argument("--choice", help="--model-choice of every case (default: the CLI's)")
    args = parser.parse_args()
    repo = args.repo.resolve()
    global CHOICE
    CHOICE = ("--model-choice", args.choice) if args.choice else ()
    print(f"repo {repo}; baseline (before): {BEFORE_S}")
    print(
        f"{'case':<22} {'rows':>6} {'wall_s':>8} {'cpu_s':>7} {'cand':>4} {'s/cand':>9} {'ms/row':>8}  chosen"
    )
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for rows in args.rows:
            csv = folder / f"{args.robot}_{rows}.csv"
            _study(repo, "simulate", "--robot", args.robot, "--poses", str(rows),
                   "--noise-mm", "0.05", "--seed", "0", "--out", str(csv))  # fmt: skip
            figures = _auto(
                repo, folder / f"cal{rows}", "--robot", args.robot, "--measurements", str(csv)
            )
            print(_line(f"{args.robot} simulated", rows, figures), flush=True)
        for line in _ur10_cases(args, repo, folder):
            print(line, flush=True)


if __name__ == "__main__":
    main()
