"""How ``calibrate(method="ga+lm")`` scales with the number of poses, 10 to 10 000.

The GA looks for the basin on at most ``ga_poses`` = 50 of the poses; least squares uses
all of them. Each pose count runs in its own process (imports and simulating the
measurements are not timed; the time is ``calibrate`` itself, best of ``--repeats``),
with an address-space limit (``--memory-gib``) and a timeout, so that a step that grows
faster than linearly fails alone instead of taking the machine's memory. All the counts
run ``--rounds`` times over; each count keeps its best round. The cell is
``study simulate --truth offsets --noise-mm 0.02 --seed SEED``.

Prints a table, a linear fit of time against poses and its R^2, and writes
``benchmarks/scale.png`` (matplotlib, Agg). Target: 5 000 poses in at most 5 s.

Usage:
    python benchmarks/bench_scale.py [--seed 0] [--repeats 3] [--rounds 3] [--out benchmarks/scale.png]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
POSES = (10, 20, 50, 100, 200, 500, 1000, 2000, 5000, 10000)
TARGET_S = 5.0
TARGET_POSES = 5000

WORKER = r"""
import json, sys, time
import study  # first: the package may set the process' BLAS thread policy
import numpy as np
from study import load_robot
from study.simulation import MeasuringDevice, make_truth
from study.calibration import CalibrationSettings, calibrate
from study.measurements import Measurements

poses, seed, repeats = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
robot = load_robot("ur5")
streams = [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(3)]
truth = make_truth(robot, "offsets", streams[0])
q = robot.sample_configurations(poses, streams[1])
positions, _, _ = MeasuringDevice(noise_m=2e-5).measure(truth.tool_pose(q), streams[2])
measurements = Measurements.from_arrays(q, positions, source="<bench>")
best, timing = float("inf"), None
for _ in range(repeats):
    start = time.perf_counter()
    settings = CalibrationSettings(method="ga+lm", seed=seed)
    result = calibrate(robot, measurements, settings, progress=False)
    seconds = time.perf_counter() - start
    if seconds < best:
        best, timing = seconds, result.timing_s
train = result.residuals["train"]["after"]["rms_mm"]
out = {"poses": poses, "seconds": best, "timing": timing, "generations": result.ga.generations}
print(json.dumps({**out, "train_rms_mm": train}))
"""


def measure(poses: int, seed: int, repeats: int, memory_gib: float, timeout_s: float) -> dict:
    limit = int(memory_gib * 2**30)

    def cap():
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))

    try:
        done = subprocess.run(
            [sys.executable, "-c", WORKER, str(poses), str(seed), str(repeats)],
            env=dict(os.environ),
            capture_output=True,
            text=True,
            timeout=timeout_s,
            preexec_fn=cap,
        )
    except subprocess.TimeoutExpired:
        return {"poses": poses, "error": f"timed out after {timeout_s:g} s"}
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or ["?"])[-1]
        return {"poses": poses, "error": f"failed: {last[:80]}"}
    return json.loads(done.stdout.strip().splitlines()[-1])


def linear_fit(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    """Slope, intercept and R^2 of the least-squares line through (x, y)."""
    slope, intercept = np.polyfit(x, y, 1)
    residual = y - (intercept + slope * x)
    return (
        float(slope),
        float(intercept),
        float(1.0 - residual @ residual / np.sum((y - y.mean()) ** 2)),
    )


def plot(points: list[dict], fits: dict, path: Path) -> None:
    """Time against poses, linear and log-log, with the linear fits."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = np.array([p["poses"] for p in points], float)
    series = {
        "calibrate, ga+lm": np.array([p["seconds"] for p in points]),
        "identifiability + least squares": np.array(
            [p["timing"].get("identifiability_s", 0) + p["timing"].get("lm_s", 0) for p in points]
        ),
    }
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.8))
    grid = np.linspace(n.min(), n.max(), 200)
    for ax, log in zip(axes, (False, True), strict=True):
        for (label, t), marker in zip(series.items(), ("o", "s"), strict=True):
            slope, intercept, r2 = fits[label]
            (line,) = ax.plot(n, t, marker, label=label)
            ax.plot(
                grid,
                intercept + slope * grid,
                "-",
                color=line.get_color(),
                alpha=0.6,
                label=f"{intercept:.3f} s + {slope * 1e3:.4f} ms/pose, R² {r2:.4f}",
            )
        top = max(float(t.max()) for t in series.values())
        if log or 3 * top > TARGET_S:
            ax.axhline(TARGET_S, color="grey", ls=":", label=f"target at {TARGET_POSES} poses")
        else:  # the target would squash the data: say where it is instead
            ax.set_ylim(0, 1.15 * top)
            ax.text(
                0.02,
                0.97,
                f"target: {TARGET_S:g} s at {TARGET_POSES} poses (off this scale)",
                transform=ax.transAxes,
                va="top",
                fontsize=7,
                color="grey",
            )
        if log:
            ax.set_xscale("log")
            ax.set_yscale("log")
        ax.set(xlabel="poses", ylabel="time, s", title="log-log" if log else "calibration time")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=6.5)
    fig.tight_layout()
    fig.savefig(path, dpi=100, metadata={"Software": None})
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--repeats", type=int, default=3, help="calibrations per count and round: the best"
    )
    parser.add_argument(
        "--rounds",
        type=int,
        default=3,
        help="passes over all the counts, each count in a fresh process per pass: the best "
        "(a slow spell of the machine then hits one pass of a count, not all of them)",
    )
    parser.add_argument("--memory-gib", type=float, default=6.0, help="address-space limit per run")
    parser.add_argument("--timeout-s", type=float, default=300.0, help="time limit per run")
    parser.add_argument("--out", type=Path, default=HERE / "scale.png")
    args = parser.parse_args(argv)

    blas = {k: v for k, v in os.environ.items() if k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")}
    print(
        f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f} at start; "
        f"BLAS variables {blas or 'unset'}; PYTHONPATH {os.environ.get('PYTHONPATH', 'unset')}"
    )
    header = f"{'poses':>6} {'calibrate s':>12} {'identif. s':>11} {'GA s':>7} {'GA gens':>8}"
    print(header + f" {'LS s':>7} {'train mm':>9}")
    best: dict[int, dict] = {}
    for round_ in range(args.rounds):
        for poses in POSES:
            point = measure(poses, args.seed, args.repeats, args.memory_gib, args.timeout_s)
            current = best.get(poses, {})  # keep the fastest success; an error only if none
            faster = "error" not in point and point["seconds"] < current.get("seconds", 0)
            if not current or "error" in current or faster:
                best[poses] = point
        print(f"round {round_ + 1} of {args.rounds} done", flush=True)
    points = []
    for poses in POSES:
        point = best[poses]
        if "error" in point:
            print(f"{poses:>6} {point['error']}")
            continue
        points.append(point)
        t = point["timing"]
        print(
            f"{poses:>6} {point['seconds']:>12.3f} {t.get('identifiability_s', 0):>11.3f} "
            f"{t.get('ga_s', 0):>7.3f} {point['generations']:>8} {t.get('lm_s', 0):>7.3f} "
            f"{point['train_rms_mm']:>9.4f}",
            flush=True,
        )
    n = np.array([p["poses"] for p in points], float)
    t = np.array([p["seconds"] for p in points])
    slope, intercept, r2 = linear_fit(n, t)
    print(
        f"\nlinear fit of calibrate time over {len(points)} counts: "
        f"{intercept:.3f} s + {slope * 1e3:.4f} ms x poses, R^2 = {r2:.4f}"
    )
    growing = np.array(
        [p["timing"].get("identifiability_s", 0) + p["timing"].get("lm_s", 0) for p in points]
    )
    g_slope, g_intercept, g_r2 = linear_fit(n, growing)
    print(
        f"the part that grows with the poses (identifiability + least squares): "
        f"{g_intercept:.3f} s + {g_slope * 1e3:.4f} ms x poses, R^2 = {g_r2:.4f}; "
        f"the GA (at most 50 poses) {np.mean([p['timing'].get('ga_s', 0) for p in points]):.3f} s "
        f"on average"
    )
    fits = {"calibrate, ga+lm": (slope, intercept, r2)}
    fits["identifiability + least squares"] = (g_slope, g_intercept, g_r2)
    plot(points, fits, args.out)
    print(f"wrote {args.out}")
    at = {p["poses"]: p["seconds"] for p in points}
    print(f"load average at the end {os.getloadavg()[0]:.1f}")
    print(f"\n{'figure':<34} {'measured':<36} {'target':<14} met")
    value = f"{at[TARGET_POSES]:.2f} s" if TARGET_POSES in at else "did not run"
    met = TARGET_POSES in at and at[TARGET_POSES] <= TARGET_S
    print(
        f"{'ga+lm calibrate, 5000 poses':<34} {value:<36} {'<= 5 s':<14} {'yes' if met else 'NO'}"
    )
    linear = len(points) == len(POSES) and g_r2 >= 0.99
    value = f"R^2 {g_r2:.4f} (total {r2:.4f}), {len(points)}/{len(POSES)} ran"
    print(
        f"{'growth linear, 10-10 000 poses':<34} {value:<36} {'R^2 >= 0.99':<14} "
        f"{'yes' if linear else 'NO'}"
    )


if __name__ == "__main__":
    main()
