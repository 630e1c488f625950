"""``--model auto`` (the one rule, ``staged``) against the former default on the real files.

Each case is one whole ``study calibrate`` process, timed from outside (wall seconds and
the child's CPU seconds, user + system; on a shared machine the wall time also counts the
other processes' share of the cores): the UR10 of Landgraf et al., series C (2 773 rows,
``--mapping landgraf_ur10 --robot ur10``) and the UR5 grid of Jacobi (1 000 rows,
``--mapping jacobi_ur5 --robot ur5``), both with ``--measurement-frame unknown
--tool-point unknown --seed 1``, each with ``--model-choice staged`` (the one rule) and
with the D-H family's former default beside it, ``--model-choice one_se_step`` (the
geometric candidates, then G against G+compliance). A file not in the data folder
(``STUDY_SHARED_DATA``) is skipped with a note.
``--repo`` times another checkout (e.g. the one before, for the baseline beside).

Printed beside :data:`BEFORE_S` (docs/method.md, "One rule for ``--model auto``": the
commit and the machine they were measured on).

Usage:
    python benchmarks/bench_staged.py [--repo PATH] [--cases ur10,ur5] [--choices staged,one_se_step]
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
#: ``/work/main`` at 0ba55f8 (the one rule the default), this script on the 2-core shared
#: machine at load 1.1-1.3, just before this branch's own run: wall / CPU seconds of the
#: whole process (the issue's idle-machine figures: UR10 staged 40 wall / 36 CPU).
BEFORE_S = {
    ("ur10", "staged"): "62.1 wall / 52.1 CPU",
    ("ur10", "one_se_step"): "18.5 wall / 16.5 CPU",
    ("ur5", "staged"): "230.3 wall / 197.9 CPU",
    ("ur5", "one_se_step"): "49.2 wall / 44.7 CPU",
}
CASES = {
    "ur10": ("ur10", "landgraf_ur10_leica_series_c_random_poses.csv", "landgraf_ur10"),
    "ur5": ("ur5", "jacobi_ur5_lasertracker_grid.csv", "jacobi_ur5"),
}


def _study(repo: Path, *args: str) -> tuple[float, float]:
    """Run ``python -m study ARGS`` from ``repo`` (its ``study`` first on the path): (wall, CPU s)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    env = dict(os.environ, PYTHONPATH=str(repo))
    done = subprocess.run(
        [sys.executable, "-m", "study", *args], cwd=repo, env=env, capture_output=True, text=True
    )
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode:
        raise SystemExit(f"study {' '.join(args)} failed:\n{done.stderr}")
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def run_case(repo: Path, out: Path, case: str, choice: str) -> dict | None:
    """Time one ``study calibrate``; its wall and CPU seconds and choice (None: no file)."""
    sys.path.insert(0, str(repo))
    from study import resources

    robot, name, mapping = CASES[case]
    folder = resources.data_dir()
    data = Path(name) if folder is None else folder / name
    if not data.is_file():
        return None
    extra = ("--model-choice", choice)
    wall, cpu = _study(
        repo, "calibrate", "--robot", robot, "--measurements", str(data), "--mapping", mapping,
        "--measurement-frame", "unknown", "--tool-point", "unknown", "--model", "auto",
        *extra, "--seed", "1", "--out", str(out), "--quiet", "--force",
    )  # fmt: skip
    report = json.loads((out / "report.json").read_text())
    return {"wall_s": wall, "cpu_s": cpu, "chosen": report["model_choice"]["chosen"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repo", type=Path, default=REPO, help="the checkout to time")
    parser.add_argument("--cases", default="ur10,ur5")
    parser.add_argument("--choices", default="staged,one_se_step")
    args = parser.parse_args()
    repo = args.repo.resolve()
    print(f"repo {repo}")
    print(f"{'case':<6} {'choice':<8} {'wall_s':>7} {'cpu_s':>7}  {'chosen':<40} before")
    with tempfile.TemporaryDirectory() as tmp:
        for case in args.cases.split(","):
            for choice in args.choices.split(","):
                figures = run_case(repo, Path(tmp) / f"{case}_{choice}", case, choice)
                before = BEFORE_S.get((case, choice), "")
                if figures is None:
                    print(f"{case:<6} {choice:<8} skipped: {CASES[case][1]} not found")
                    continue
                print(
                    f"{case:<6} {choice:<8} {figures['wall_s']:>7.1f} {figures['cpu_s']:>7.1f}  "
                    f"{figures['chosen']:<40} {before}",
                    flush=True,
                )


if __name__ == "__main__":
    main()
