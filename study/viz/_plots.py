"""The figures of a study (matplotlib, Agg, PNG without run-dependent metadata)."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from study.calibration import CalibrationResult

from pathlib import Path

import numpy as np

from study.export import save_figure


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def trials_plot(report: dict, path: Path) -> None:
    """Per-trial deviations at each target, calibrated against conventional."""
    plt = _pyplot()
    rows = report["table1"]
    labels = [f"{r['point']}{r['trial']}" for r in rows]
    x = np.arange(len(rows))
    fig, ax = plt.subplots(figsize=(7, 3.6))
    ax.bar(
        x - 0.2,
        [r["conventional_mm"] for r in rows],
        0.4,
        label="conventional (nominal model)",
        color="#d08030",
    )
    ax.bar(x + 0.2, [r["calibrated_mm"] for r in rows], 0.4, label="calibrated", color="#3070e0")
    ax.axhline(
        report["paper"]["calibrated"]["mean_mm"],
        color="grey",
        ls="--",
        lw=1,
        label="paper, calibrated mean",
    )
    ax.set_xticks(x, labels)
    ax.set(ylabel="position deviation, mm", title="Table 1: deviation per trial")
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)


def workspace_plot(before_mm: np.ndarray, after_mm: np.ndarray, path: Path) -> None:
    """Distribution of the position error over random configurations, before and after."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(8, 3.4))
    axes[0].hist(before_mm, bins=40, color="#d08030")
    axes[0].set(title="nominal model", xlabel="position error, mm", ylabel="configurations")
    axes[1].hist(after_mm * 1e3, bins=40, color="#3070e0")
    axes[1].set(title="calibrated model", xlabel="position error, µm")
    fig.suptitle(f"Error over {len(before_mm)} random configurations (noise free)")
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)


def offsets_plot(result: CalibrationResult, x_reference: np.ndarray, path: Path) -> None:
    """Recovered parameters against those of a noise-free many-pose fit, identifiable subspace."""
    plt = _pyplot()
    index = np.flatnonzero(result.identified)
    milli = 1e3  # m -> mm and rad -> mrad alike
    fig, ax = plt.subplots(figsize=(4.6, 4.2))
    truth, found = x_reference[index] * milli, result.x[index] * milli
    ax.errorbar(
        truth, found, yerr=np.nan_to_num(result.std[index]) * milli, fmt="o", ms=4, capsize=2
    )
    limit = max(np.max(np.abs(truth)), np.max(np.abs(found)), 1e-6) * 1.1
    ax.plot([-limit, limit], [-limit, limit], color="grey", lw=1)
    ax.set(
        xlabel="true (noise-free fit), mm or mrad",
        ylabel="recovered, mm or mrad",
        title=f"{len(index)} identifiable parameters ({result.model.kind})",
    )
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)


def vision_plot(vision: dict, path: Path, magnify: float = 100.0) -> None:
    """Pick errors over the conveyor plane, conventional and calibrated, as magnified arrows."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(8, 3.8), sharey=True)
    picks = {k: vision["_picks"][k] for k in ("conventional", "calibrated")}
    errors = {
        k: np.linalg.norm(np.asarray(p["reached_m"]) - np.asarray(p["objects_m"]), axis=1) * 1e3
        for k, p in picks.items()
    }
    top = max(float(e.max()) for e in errors.values())
    for ax, (key, p) in zip(axes, picks.items(), strict=True):
        objects, reached = np.asarray(p["objects_m"]), np.asarray(p["reached_m"])
        d = (reached - objects)[:, :2]
        art = ax.quiver(
            objects[:, 0],
            objects[:, 1],
            d[:, 0],
            d[:, 1],
            errors[key],
            angles="xy",
            scale_units="xy",
            scale=1 / magnify,
            cmap="viridis",
            clim=(0, top),
            width=0.006,
        )
        ax.scatter(objects[:, 0], objects[:, 1], s=6, color="black")
        ax.set(title=f"{key}: mean {errors[key].mean():.3f} mm", xlabel="x, m", aspect="equal")
    fig.colorbar(art, ax=axes, label="pick error, mm")
    axes[0].set_ylabel("y, m")
    fig.suptitle(f"Pick loop errors on the conveyor plane (arrows ×{magnify:g})")
    save_figure(fig, path)
    plt.close(fig)


def convergence_plot(result: CalibrationResult, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    log = result.ga.logbook
    fig, ax = plt.subplots(figsize=(6, 3.6))
    ax.semilogy(log.select("gen"), log.select("min"), label="best")
    ax.semilogy(log.select("gen"), log.select("median"), label="median", alpha=0.7)
    unit = "RMS position error, mm" if result.settings.fitness == "absolute" else "eq. 6 fitness"
    ax.set(xlabel="generation", ylabel=unit, title="GA convergence")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)


def sweep_plot(configs: list, reports: list[dict], path: Path) -> None:
    """Accuracy against number of poses and against noise, one line per method.

    Pass it as ``sweep_figure`` to :func:`study.experiment.run_sweep`.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(8, 3.4))
    for ax, (key, label) in zip(axes, (("poses", "poses"), ("noise_mm", "noise, mm")), strict=True):
        by_method: dict[str, list] = {}
        for config, report in zip(configs, reports, strict=True):
            method = f"{config.calibration.model}/{config.calibration.method}"
            by_method.setdefault(method, []).append(
                (getattr(config.device, key), report["summary"]["calibrated"]["mean_mm"])
            )
        for method, points in sorted(by_method.items()):
            points.sort()
            xs = sorted({p[0] for p in points})
            ys = [
                sum(v for x2, v in points if x2 == x) / sum(1 for x2, _ in points if x2 == x)
                for x in xs
            ]
            ax.plot(xs, ys, "o-", label=method)
        ax.set(
            xlabel=label, ylabel="calibrated mean deviation, mm", title=f"accuracy against {label}"
        )
        ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)
