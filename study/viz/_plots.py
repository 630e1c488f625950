"""The figures of a study (matplotlib, Agg, PNG without run-dependent metadata)."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from study.calibration import CalibrationResult

from pathlib import Path

import numpy as np

from ._figure import AFTER_COLOR, BEFORE_COLOR, log_axis, new_figure, save_figure


def trials_plot(report: dict, path: Path) -> None:
    """Per-trial deviations at each target, calibrated against conventional."""
    rows = report["table1"]
    labels = [f"{r['point']}{r['trial']}" for r in rows]
    x = np.arange(len(rows))
    fig, axes = new_figure(7.0, 3.9, margins_in=(0.7, 0.45, 0.15, 0.75))
    ax = axes[0][0]
    ax.bar(
        x - 0.2,
        [r["conventional_mm"] for r in rows],
        0.4,
        label="conventional (nominal model)",
        color=BEFORE_COLOR,
    )
    ax.bar(x + 0.2, [r["calibrated_mm"] for r in rows], 0.4, label="calibrated", color=AFTER_COLOR)
    ax.axhline(
        report["paper"]["calibrated"]["mean_mm"],
        color="grey",
        ls="--",
        lw=1,
        label="paper, calibrated mean",
    )
    ax.set_xticks(x, labels)
    ax.set(ylabel="position deviation, mm")
    ax.set_title("Table 1: deviation per trial", loc="left", fontsize=10, pad=22)
    ax.legend(loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=3, fontsize=8, frameon=False)
    save_figure(fig, path)


def workspace_plot(before_mm: np.ndarray, after_mm: np.ndarray, path: Path) -> None:
    """Distribution of the position error over random configurations, before and after."""
    fig, grid = new_figure(8.0, 3.6, 1, 2, margins_in=(0.75, 0.55, 0.2, 0.65))
    axes = grid[0]
    axes[0].hist(before_mm, bins=40, color=BEFORE_COLOR)
    axes[0].set(title="nominal model", xlabel="position error, mm", ylabel="configurations")
    axes[1].hist(after_mm * 1e3, bins=40, color=AFTER_COLOR)
    axes[1].set(title="calibrated model", xlabel="position error, µm")
    fig.suptitle(f"Error over {len(before_mm)} random configurations (noise free)")
    save_figure(fig, path)


def vision_plot(vision: dict, path: Path, magnify: float = 100.0) -> None:
    """Pick errors over the conveyor plane, conventional and calibrated, as magnified arrows."""
    fig, grid = new_figure(8.0, 3.8, 1, 2, margins_in=(0.7, 0.5, 1.2, 0.6), gap_in=(0.3, 0.5))
    axes = grid[0]
    axes[1].sharey(axes[0])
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
    fig.colorbar(art, cax=fig.add_axes((1 - 1.0 / 8.0, 0.5 / 3.8, 0.15 / 8.0, 1 - 1.1 / 3.8)),
                 label="pick error, mm")  # fmt: skip
    axes[0].set_ylabel("y, m")
    fig.suptitle(f"Pick loop errors on the conveyor plane (arrows ×{magnify:g})")
    save_figure(fig, path)


def offsets_plot(result: CalibrationResult, x_reference: np.ndarray, path: Path) -> None:
    """Recovered parameters against a noise-free many-pose fit, one panel per unit."""
    from ._calibration_plots import SHOWN_UNITS

    index = np.flatnonzero(result.identified)
    units = np.array(result.model.units)[index]
    kinds = [u for u in SHOWN_UNITS if u in set(units)] + sorted(set(units) - set(SHOWN_UNITS))
    fig, grid = new_figure(3.9 * len(kinds) + 0.2, 4.4, 1, len(kinds),
                           margins_in=(0.8, 0.55, 0.2, 0.75), gap_in=(0.9, 0.5))  # fmt: skip
    for ax, unit in zip(grid[0], kinds, strict=True):
        factor, shown = SHOWN_UNITS.get(unit, (1.0, unit))
        mine = index[units == unit]
        truth, found = x_reference[mine] * factor, result.x[mine] * factor
        ax.errorbar(truth, found, yerr=np.nan_to_num(result.std[mine]) * factor, fmt="o", ms=4,
                    capsize=2, color=AFTER_COLOR)  # fmt: skip
        limit = max(np.max(np.abs(truth)), np.max(np.abs(found)), 1e-9) * 1.1
        ax.plot([-limit, limit], [-limit, limit], color="grey", lw=1)
        ax.set(xlabel=f"true (noise-free fit), {shown}", ylabel=f"recovered ± 1σ, {shown}",
               title=f"{len(mine)} in {shown}")  # fmt: skip
    fig.suptitle(f"{len(index)} identifiable parameters ({result.model.kind})", fontsize=10,
                 x=0.02, ha="left", y=1 - 0.08 / 4.4, va="top")  # fmt: skip
    save_figure(fig, path)


def _swept(configs: list) -> dict[str, list]:
    """The config keys (``section.key``) whose values differ across ``configs``, with them."""
    flat = []
    for config in configs:
        row = {}
        for section, values in config.to_dict().items():
            if isinstance(values, dict):
                row.update({f"{section}.{k}": v for k, v in values.items()})
            else:
                row[section] = values
        flat.append(row)
    keys = [k for k in flat[0] if len({repr(r.get(k)) for r in flat}) > 1]
    return {k: [r.get(k) for r in flat] for k in keys}


#: Words for the units at the end of a config key (SI inside, these units at the edges).
_UNITS = {"_mm": "mm", "_deg": "degrees", "_kg": "kg", "_m": "m", "_rad": "rad", "_s": "s"}


def swept_label(key: str) -> str:
    """An axis label for a swept config key: its name in words, its unit, the key.

    Example:
        >>> swept_label("device.noise_mm")
        'noise, mm (device.noise_mm)'
        >>> swept_label("calibration.compliance")
        'compliance (calibration.compliance)'
    """
    name = key.rsplit(".", 1)[-1]
    unit = next((u for suffix, u in _UNITS.items() if name.endswith(suffix)), "")
    if unit:
        name = name[: name.rindex("_")]
    words = name.replace("_", " ")
    return f"{words}, {unit} ({key})" if unit else f"{words} ({key})"


def sweep_plot(configs: list, reports: list[dict], path: Path) -> None:
    """Calibrated (solid) and nominal (dashed) mean deviation against each swept key.

    One panel per swept key, its values on the x axis (in order; text values as
    categories), one line per combination of the other swept keys. Pass it as
    ``sweep_figure`` to :func:`study.experiment.run_sweep`.
    """
    swept = _swept(configs) or {"run": list(range(len(configs)))}
    fig, grid = new_figure(4.6 * len(swept) + 0.2, 4.0, 1, len(swept),
                           margins_in=(0.75, 0.55, 0.2, 0.9), gap_in=(0.8, 0.5))  # fmt: skip
    for ax, (key, values) in zip(grid[0], swept.items(), strict=True):
        numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)
        order = sorted(
            {repr(v): v for v in values}.values(), key=lambda v: v if numeric else str(v)
        )
        position = {repr(v): (float(v) if numeric else i) for i, v in enumerate(order)}
        lines: dict[str, list] = {}
        for i, report in enumerate(reports):
            others = ", ".join(f"{k}={v[i]}" for k, v in swept.items() if k != key)
            lines.setdefault(others, []).append((position[repr(values[i])], report["summary"]))
        for n, (others, points) in enumerate(sorted(lines.items())):
            points.sort(key=lambda p: p[0])
            xs = [p[0] for p in points]
            color = f"C{n % 10}"
            ax.plot(xs, [p[1]["calibrated"]["mean_mm"] for p in points], "o-", color=color,
                    label=f"calibrated {others}".strip())  # fmt: skip
            ax.plot(xs, [p[1]["conventional"]["mean_mm"] for p in points], "s--", color=color,
                    label=f"nominal {others}".strip(), alpha=0.6)  # fmt: skip
            for x, (_, summary) in zip(xs, points, strict=True):
                ax.annotate(f"{summary['calibrated']['mean_mm']:.3g}", (x, summary["calibrated"]["mean_mm"]),
                            xytext=(7, -3), textcoords="offset points", fontsize=7, color=color)  # fmt: skip
        if not numeric:
            ax.set_xticks(list(position.values()), [str(v).lower() for v in order])
            ax.set_xlim(-0.5, len(order) - 0.5)
        log_axis(ax, minor_labels=True)
        ax.set(xlabel=swept_label(key), ylabel="mean deviation at the targets, mm")
        ax.legend(loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=2, fontsize=7, frameon=False)
    save_figure(fig, path)
