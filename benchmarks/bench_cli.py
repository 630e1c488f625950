"""Wall times of whole ``study`` commands (imports included), each beside its baseline.

Each command runs in its own process (``python -m study ...``), ``--repeats`` times,
interleaved with its baseline; the table gives the best and the median wall time.

* ``study calibrate --method ga+lm`` on 50 poses (target <= 1.5 s), with the accuracy it
  reaches (RMS of |truth - calibrated| over 500 fresh noise-free configurations).
* ``study calibrate --method lm`` on 5 000 poses (target: at least 5x faster than the
  reference), and where its time goes (``timing.json``: identifiability, least squares;
  the rest is imports, reading the file and writing the outputs).
* The reference, a straightforward script (``benchmarks/reference_calibration.py``, run as
  its own process):
  the 24 offsets applied to the joint placements (``robot.model_with_offsets``),
  Pinocchio FK in a Python loop, a finite-difference Jacobian,
  ``scipy.optimize.least_squares`` over all 24 offsets; on 50 and 5 000 poses.
* ``study run configs/paper.toml`` (target <= 30 s).
* The default ``study calibrate`` (ga+lm, its figures and report.html) on 50 poses of
  ``study simulate --truth factory-like:seed=1 --poses 50 --noise-mm 0.02 --seed 1``
  (target <= 1.0 s), beside the same command in ``--baseline CHECKOUT`` (another
  checkout, e.g. the main branch's, run with that folder as its working directory), with
  the CPU seconds of each process (user + system, its figures' processes included: wall
  time on a busy machine says little), each with its modules' bytecode cached (as an
  installed package has it) and compiled at start (``PYTHONDONTWRITEBYTECODE=1``, as this
  machine sets it). ``--default-only`` runs this case alone.

The measurements are ``study simulate --truth offsets --noise-mm 0.02 --seed SEED``.

Usage:
    python benchmarks/bench_cli.py [--seed 0] [--repeats 3] [--baseline /work/main] [--default-only]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
#: The environment every command runs in: this process' as it started (importing ``study``
#: here later must not change what the commands, the reference included, inherit).
ENVIRONMENT = dict(os.environ)
TARGET_GA_LM_S = 1.5
TARGET_SPEEDUP = 5.0
TARGET_RUN_S = 30.0
TARGET_GA_LM_MM = 0.03
TARGET_DEFAULT_S = 1.0

REFERENCE = ROOT / "benchmarks" / "reference_calibration.py"


def run(command: list[str], cwd: Path, env: dict[str, str] | None = None) -> tuple[float, str]:
    """Wall time of one process, and its output; a failure stops the benchmark."""
    start = time.perf_counter()
    done = subprocess.run(
        command, cwd=cwd, capture_output=True, text=True, env=ENVIRONMENT if env is None else env
    )
    seconds = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(command)} failed ({done.returncode}):\n{done.stderr}")
    return seconds, done.stdout


def study(*args: str) -> list[str]:
    return [sys.executable, "-m", "study", *args]


def held_out_rms_mm(folder: Path, seed: int) -> float:
    """|truth - calibrated| RMS over 500 fresh configurations, truth as study simulate's."""
    from study import load_robot
    from study.export import load_calibration
    from study.simulation import make_truth

    robot = load_robot("ur5")
    truth = make_truth(
        robot, "offsets", np.random.default_rng(np.random.SeedSequence(seed).spawn(3)[0])
    )
    q = robot.sample_configurations(500, np.random.default_rng(np.random.SeedSequence([seed, 7])))
    _, model, x = load_calibration(folder)
    calibrated = robot.tool_position(q, model=model.pinocchio_model(x))
    return float(np.sqrt(np.mean(np.sum((calibrated - truth.tool_position(q)) ** 2, axis=1)))) * 1e3


def summary(times: list[float]) -> str:
    return f"best {min(times):.2f} s, median {statistics.median(times):.2f} s"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--skip-run", action="store_true", help="leave out study run")
    parser.add_argument("--baseline", type=Path, help="a checkout to time the default case in")
    parser.add_argument("--default-only", action="store_true", help="only the default case")
    args = parser.parse_args(argv)
    if args.default_only:
        default_case(args.repeats, args.baseline)
        return

    blas = {k: v for k, v in os.environ.items() if k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")}
    print(
        f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f} at start; "
        f"BLAS variables {blas or 'unset'}; PYTHONPATH {os.environ.get('PYTHONPATH', 'unset')}"
    )
    with tempfile.TemporaryDirectory(prefix="bench-cli-") as tmp:
        tmp = Path(tmp)
        files = {}
        for poses in (50, 5000):
            files[poses] = tmp / f"m{poses}.csv"
            run(
                study(
                    "simulate",
                    "--truth",
                    "offsets",
                    "--poses",
                    str(poses),
                    "--noise-mm",
                    "0.02",
                    "--seed",
                    str(args.seed),
                    "--out",
                    str(files[poses]),
                ),
                ROOT,
            )
        times: dict[str, list[float]] = {}
        notes: dict[str, str] = {}
        breakdown: list[dict] = []
        cases = {
            "ga+lm, 50 poses": study(
                "calibrate",
                "--measurements",
                str(files[50]),
                "--method",
                "ga+lm",
                "--out",
                str(tmp / "ga_lm_50"),
                "--force",
                "--quiet",
            ),
            "reference, 50 poses": [sys.executable, str(REFERENCE), str(files[50])],
            "lm, 5000 poses": study(
                "calibrate",
                "--measurements",
                str(files[5000]),
                "--method",
                "lm",
                "--out",
                str(tmp / "lm_5000"),
                "--force",
                "--quiet",
            ),
            "reference, 5000 poses": [sys.executable, str(REFERENCE), str(files[5000])],
        }
        if "--cv" in run(study("calibrate", "--help"), ROOT)[1]:  # k-fold CV in the report
            cases["lm, 5000 poses, --cv 0"] = study(
                "calibrate",
                "--measurements",
                str(files[5000]),
                "--method",
                "lm",
                "--cv",
                "0",
                "--out",
                str(tmp / "lm_5000_cv0"),
                "--force",
                "--quiet",
            )
        for _ in range(args.repeats):
            for name, command in cases.items():
                seconds, out = run(command, ROOT)
                times.setdefault(name, []).append(seconds)
                notes[name] = out.strip().splitlines()[0]
                if name == "lm, 5000 poses":
                    timing = json.loads((tmp / "lm_5000" / "timing.json").read_text())
                    breakdown.append({**timing, "wall_s": seconds})
        accuracy = held_out_rms_mm(tmp / "ga_lm_50", args.seed)
        if not args.skip_run:
            seconds, out = run(
                study(
                    "run",
                    str(ROOT / "configs" / "paper.toml"),
                    "--out",
                    str(tmp / "paper"),
                    "--force",
                    "--quiet",
                ),
                ROOT,
            )
            times["study run configs/paper.toml"] = [seconds]
            notes["study run configs/paper.toml"] = out.strip().splitlines()[0]
        seconds, _ = run(
            [
                sys.executable,
                "-c",
                "import study.cli, study.calibration, study.measurements, "
                "study.export, deap.tools, tqdm",
            ],
            ROOT,
        )
        times["imports alone (study.cli, calibration, ...)"] = [seconds]

    print(f"\n{'command':<40} {'wall time':<34} first line of output")
    for name, values in times.items():
        print(f"{name:<40} {summary(values):<34} {notes.get(name, '')[:90]}")
    fastest = min(breakdown, key=lambda t: t["wall_s"])
    rest = fastest["wall_s"] - fastest["total_s"]
    other = fastest["total_s"] - fastest["identifiability_s"] - fastest["lm_s"]  # in cmd_calibrate
    print(
        f"\nlm on 5000 poses, fastest run: wall {fastest['wall_s']:.2f} s = identifiability "
        f"{fastest['identifiability_s']:.2f} s + least squares {fastest['lm_s']:.2f} s + the rest "
        f"of cmd_calibrate (loading the robot, reading the file, cross-validation) {other:.2f} s "
        f"+ imports and writing the outputs {rest:.2f} s"
    )

    ga_lm = min(times["ga+lm, 50 poses"])
    speedup = min(times["reference, 5000 poses"]) / min(times["lm, 5000 poses"])
    rows = [
        (
            "study calibrate --method ga+lm, 50 poses",
            f"{ga_lm:.2f} s, held-out {accuracy:.4f} mm",
            f"<= {TARGET_GA_LM_S} s, <= {TARGET_GA_LM_MM} mm",
            ga_lm <= TARGET_GA_LM_S and accuracy <= TARGET_GA_LM_MM,
        ),
        (
            "study calibrate --method lm, 5000 poses",
            f"{min(times['lm, 5000 poses']):.2f} s, "
            f"{speedup:.1f}x the reference ({min(times['reference, 5000 poses']):.2f} s)",
            f">= {TARGET_SPEEDUP:g}x",
            speedup >= TARGET_SPEEDUP,
        ),
    ]
    if "lm, 5000 poses, --cv 0" in times:
        cv0 = min(times["lm, 5000 poses, --cv 0"])
        ratio = min(times["reference, 5000 poses"]) / cv0
        rows.append(
            (
                "... with --cv 0 (no k-fold CV in the report)",
                f"{cv0:.2f} s, {ratio:.1f}x",
                f">= {TARGET_SPEEDUP:g}x",
                ratio >= TARGET_SPEEDUP,
            )
        )
    if "study run configs/paper.toml" in times:
        run_s = times["study run configs/paper.toml"][0]
        rows.append(
            (
                "study run configs/paper.toml",
                f"{run_s:.2f} s",
                f"<= {TARGET_RUN_S:g} s",
                run_s <= TARGET_RUN_S,
            )
        )
    print(f"\nload average at the end {os.getloadavg()[0]:.1f}")
    print(f"\n{'figure':<42} {'measured':<46} {'target':<22} met")
    for name, value, target, met in rows:
        print(f"{name:<42} {value:<46} {target:<22} {'yes' if met else 'NO'}")


def cpu_of_children() -> float:
    """User plus system CPU seconds of every child process waited for so far (theirs included)."""
    import resource

    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def bytecode_environments(tmp: Path) -> dict[str, dict[str, str]]:
    """The two ways a process finds its modules' bytecode, as environments.

    ``cached``: as an installed package (pip compiles a wheel's modules; an editable
    checkout writes ``__pycache__`` on first import): every module's bytecode read from
    a cache, here ``PYTHONPYCACHEPREFIX`` under ``tmp`` (written by an untimed first run,
    so that no checkout gets files). ``compiled at start``: ``PYTHONDONTWRITEBYTECODE=1``
    with no cache, as this machine's environment sets it: the package's own modules (an
    editable checkout without ``__pycache__``) are compiled at every start, some 0.2 s.
    """
    cached = {k: v for k, v in ENVIRONMENT.items() if k != "PYTHONDONTWRITEBYTECODE"}
    cached["PYTHONPYCACHEPREFIX"] = str(tmp / "pycache")
    source = {k: v for k, v in ENVIRONMENT.items() if k != "PYTHONPYCACHEPREFIX"}
    source["PYTHONDONTWRITEBYTECODE"] = "1"
    return {"cached": cached, "compiled at start": source}


def default_case(repeats: int, baseline: Path | None) -> None:
    """The default ``study calibrate`` on 50 factory-like poses, beside ``baseline``'s.

    Wall and CPU time (user + system, the figures' second process included) of each
    process, with its bytecode cached and compiled at start
    (:func:`bytecode_environments`); the rows interleave, so that a change in the
    machine's load hits all of them.
    """
    with tempfile.TemporaryDirectory(prefix="bench-default-") as tmp:
        m = Path(tmp) / "m.csv"
        run(study("simulate", "--truth", "factory-like:seed=1", "--poses", "50",
                  "--noise-mm", "0.02", "--seed", "1", "--out", str(m)), ROOT)  # fmt: skip
        checkouts = {"this checkout": ROOT, **({"baseline": baseline} if baseline else {})}
        environments = bytecode_environments(Path(tmp))
        cases = [(c, e) for e in environments for c in checkouts]
        times: dict[tuple[str, str], list[float]] = {case: [] for case in cases}
        cpu: dict[tuple[str, str], list[float]] = {case: [] for case in cases}
        for attempt in range(repeats + 1):  # the first, untimed, fills the bytecode caches
            for name, kind in cases:
                out = Path(tmp) / f"cal-{name.replace(' ', '_')}"
                command = study("calibrate", "--measurements", str(m), "--out", str(out), "--force")
                before = cpu_of_children()
                seconds = run(command, checkouts[name], environments[kind])[0]
                if attempt:
                    times[name, kind].append(seconds)
                    cpu[name, kind].append(cpu_of_children() - before)
        print(f"\n{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f} at the end")
        print(
            f"{'study calibrate (default), 50 poses':<58} {'wall time':<32} {'CPU time':<32} target"
        )
        for (name, kind), values in times.items():
            label = f"{name} ({checkouts[name]}), bytecode {kind}"
            print(f"{label:<58} {summary(values):<32} {summary(cpu[name, kind]):<32} "
                  f"<= {TARGET_DEFAULT_S} s: {'yes' if min(values) <= TARGET_DEFAULT_S else 'NO'}")  # fmt: skip


if __name__ == "__main__":
    main()
