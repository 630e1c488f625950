"""The figures of a calibration folder: errors per pose, their spread, where, parameters.

Each takes arrays in SI units and writes one PNG (:func:`._figure.save_figure`);
mm and mrad appear only on the axes. The colours are those of :mod:`._figure`:
orange the nominal model (before), blue the calibrated one (after).
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import numpy as np

from ._figure import (
    AFTER_COLOR,
    BEFORE_COLOR,
    in_view,
    log_axis,
    new_figure,
    save_figure,
    set_title,
)

#: How each parameter unit is shown: (factor from SI, axis unit).
SHOWN_UNITS = {"m": (1e3, "mm"), "rad": (1e3, "mrad"), "rad/Nm": (1e6, "µrad/Nm")}
LEGEND_CHARS = 40  # a legend line in the convergence plot's 3.3 in right margin, at 8 pt
HOLDOUT_MARKER = dict(marker="D", facecolors="none", edgecolors="black", linewidths=0.8)


def _legend_above(axes, columns: int = 4) -> None:
    """The legend in a row above the axes, clear of the data."""
    axes.legend(
        loc="lower left", bbox_to_anchor=(0.0, 1.01), ncol=columns, fontsize=8, frameon=False
    )


def errors_plot(
    before_m: np.ndarray,
    after_m: np.ndarray,
    holdout: np.ndarray,
    noise_mm: float,
    path: Path,
) -> None:
    """|error| per pose before and after (held-out rows marked), and after's spread.

    Args:
        before_m: shape (N, 3), measured minus predicted by the nominal model, m.
        after_m: shape (N, 3), likewise by the calibrated model, m.
        holdout: shape (N,) bool, the rows held out of the fit.
        noise_mm: the estimated noise sigma per axis, mm (NaN: no noise curve).
        path: the PNG to write.
    """
    before, after = (np.linalg.norm(e, axis=1) * 1e3 for e in (before_m, after_m))
    rows = np.arange(len(before))
    figure, axes = new_figure(10.0, 3.8, 1, 2, margins_in=(0.75, 0.55, 0.2, 0.75))
    ax = axes[0][0]
    ax.scatter(rows, before, s=12, color=BEFORE_COLOR, label="nominal model")
    ax.scatter(rows, after, s=12, color=AFTER_COLOR, label="calibrated")
    if holdout.any():
        ax.scatter(rows[holdout], after[holdout], s=30, label="held out", **HOLDOUT_MARKER)
        ax.scatter(rows[holdout], before[holdout], s=30, **HOLDOUT_MARKER)
    floor = noise_mm * math.sqrt(3.0)
    if math.isfinite(floor) and floor > 0:
        ax.axhline(floor, color="grey", ls="--", lw=1, label=f"noise floor σ√3 = {floor:.3g} mm")
    log_axis(ax)
    ax.set(xlabel="pose (row of the file, in order)", ylabel="|measured − predicted|, mm")
    _legend_above(ax, 2)
    ax = axes[0][1]
    train = ~holdout
    top = float(max(after.max(initial=0.0), 3.5 * floor if math.isfinite(floor) else 0.0))
    bins = np.linspace(0.0, top * 1.02 + 1e-12, 31)
    ax.hist(  # stepfilled: one polygon, not 30 bars (the same picture, drawn faster)
        after[train],
        bins=bins,
        histtype="stepfilled",
        color=AFTER_COLOR,
        label=f"training rows ({train.sum()})",
    )
    if holdout.any():
        ax.hist(after[holdout], bins=bins, histtype="step", color="black", lw=1.2,
                label=f"held-out rows ({holdout.sum()})")  # fmt: skip
    if math.isfinite(noise_mm) and noise_mm > 0:
        r = np.linspace(0.0, bins[-1], 200)
        sigma = noise_mm
        pdf = math.sqrt(2 / math.pi) * r**2 / sigma**3 * np.exp(-(r**2) / (2 * sigma**2))
        ax.plot(r, pdf * train.sum() * (bins[1] - bins[0]), color="grey", lw=1.5,
                label=f"noise alone (σ {sigma:.3g} mm per axis)")  # fmt: skip
    ax.set(xlabel="|measured − predicted| after calibration, mm", ylabel="poses")
    _legend_above(ax, 2)
    save_figure(figure, path)


def error_map_plot(
    points_m: np.ndarray, after_m: np.ndarray, holdout: np.ndarray, path: Path
) -> None:
    """The measured points seen from above (x-y) and from the side (x-z), coloured by |error| after.

    Args:
        points_m: shape (N, 3), the measured points, m (in the measurement frame).
        after_m: shape (N, 3), measured minus predicted by the calibrated model, m.
        holdout: shape (N,) bool, the rows held out of the fit.
        path: the PNG to write.
    """
    error = np.linalg.norm(after_m, axis=1) * 1e3
    figure, axes = new_figure(10.0, 4.4, 1, 2, margins_in=(0.75, 0.55, 1.3, 0.45))
    top = max(float(error.max(initial=0.0)), 1e-9)
    art = None
    for ax, (j, name) in zip(axes[0], ((1, "y"), (2, "z")), strict=True):
        art = ax.scatter(
            points_m[:, 0], points_m[:, j], c=error, s=22, cmap="viridis", vmin=0, vmax=top
        )
        if holdout.any():
            ax.scatter(
                points_m[holdout, 0], points_m[holdout, j], s=60, label="held out", **HOLDOUT_MARKER
            )
            ax.legend(loc="lower left", bbox_to_anchor=(0.0, 1.0), fontsize=8, frameon=False)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set(xlabel="x, m", ylabel=f"{name}, m")
        set_title(ax, f"{'top' if j == 1 else 'side'} view (x-{name})")
        ax.grid(True, alpha=0.3)
    bar_axes = figure.add_axes((1 - 1.05 / 10.0, 0.55 / 4.4, 0.15 / 10.0, 1 - 1.0 / 4.4))
    bar = figure.colorbar(art, cax=bar_axes, label="|measured − predicted| after, mm")
    bar.locator = in_view(bar.locator)
    save_figure(figure, path)


def parameters_plot(parameters: list[dict], title: str, path: Path) -> None:
    """The fitted parameters with ±1σ bars, one panel per unit; those held at the prior grey.

    Args:
        parameters: :meth:`study.calibration.CalibrationResult.parameters` (SI units).
        title: said above the panels.
        path: the PNG to write.
    """
    units = sorted(
        {p["unit"] for p in parameters},
        key=lambda u: list(SHOWN_UNITS).index(u) if u in SHOWN_UNITS else 9,
    )
    groups = [[p for p in parameters if p["unit"] == u] for u in units]
    height = 1.35 + 0.17 * max(len(g) for g in groups)
    figure, axes = new_figure(3.6 * len(units) + 0.3, height, 1, len(units),
                              margins_in=(1.25, 0.55, 0.15, 0.8), gap_in=(1.3, 0.5))  # fmt: skip
    for ax, unit, group in zip(axes[0], units, groups, strict=True):
        factor, shown = SHOWN_UNITS.get(unit, (1.0, unit))
        y = np.arange(len(group))[::-1]
        value = np.array([p["value"] for p in group]) * factor
        std = np.array([np.nan if p["std"] is None else p["std"] for p in group]) * factor
        fitted = np.array([p["identified"] for p in group])
        ax.errorbar(value[fitted], y[fitted], xerr=np.nan_to_num(std[fitted]), fmt="o", ms=4,
                    capsize=2, color=AFTER_COLOR, label="fitted ± 1σ")  # fmt: skip
        if (~fitted).any():
            ax.plot(value[~fitted], y[~fitted], "x", color="grey", label="not identifiable (prior)")
        ax.axvline(0.0, color="grey", lw=0.8)
        ax.set_yticks(y, [p["name"] for p in group], fontsize=7)
        ax.set_ylim(-0.7, len(group) - 0.3)
        ax.set_xlabel(f"value, {shown}")
        ax.grid(True, axis="x", alpha=0.3)
    entries = {}  # one legend for all panels, above the first, each entry once
    for ax in axes[0]:
        entries.update(zip(*reversed(ax.get_legend_handles_labels()), strict=True))
    axes[0][0].legend(list(entries.values()), list(entries), loc="lower left",
                      bbox_to_anchor=(0.0, 1.01), ncol=2, fontsize=8, frameon=False)  # fmt: skip
    figure.suptitle(title, fontsize=10, x=0.02, ha="left", y=1 - 0.05 / height, va="top")
    save_figure(figure, path)


def convergence_data(result) -> dict:
    """What :func:`convergence_plot` draws of a calibration result, as plain values.

    Keys: ``ga`` (None, or ``gen``, ``min`` and ``median`` lists of the GA's logbook),
    ``own_axis`` (the GA's fitness is not an RMS in mm: eq. 6 on an axis of its own),
    ``trace`` (the least-squares stages, each ``stage`` and ``rms_mm``) and ``start``
    (where least squares started, or None).
    """
    ga = None
    if result.ga is not None:
        log = result.ga.logbook
        ga = {k: list(log.select(k)) for k in ("gen", "min", "median")}
    lm = result.lm or {}
    return {
        "ga": ga,
        "own_axis": result.settings.fitness != "absolute",
        "trace": [{"stage": t["stage"], "rms_mm": list(t["rms_mm"])} for t in lm.get("trace", [])],
        "start": lm.get("start"),
    }


def convergence_plot(result, path: Path) -> None:
    """Every stage on one step axis: the GA's generations, then each least-squares fit.

    The GA's absolute fitness and least squares' trace are the same quantity, the RMS of
    |measured − predicted| over the rows fitted (mm); the GA's eq. 6 fitness is not, and
    gets an axis of its own on the right.

    Args:
        result: a :class:`study.calibration.CalibrationResult`, or its
            :func:`convergence_data`.
        path: the PNG to write.
    """
    data = result if isinstance(result, dict) else convergence_data(result)
    figure, axes = new_figure(9.0, 3.8, margins_in=(0.75, 0.55, 3.3, 0.4))
    ax, step = axes[0][0], 0
    if data["ga"] is not None:
        generations = np.asarray(data["ga"]["gen"], float)
        ga_ax = ax.twinx() if data["own_axis"] else ax
        ga_ax.plot(generations, data["ga"]["min"], color="black", label="GA best")
        ga_ax.plot(generations, data["ga"]["median"], color="grey", alpha=0.7, label="GA median")
        if ga_ax is not ax:
            ga_ax.set(yscale="log", ylabel="GA fitness (eq. 6)")
            ga_ax.legend(loc="lower left", bbox_to_anchor=(1.12, 0.0), fontsize=8, frameon=False)
        step = int(generations.max(initial=0)) + 1
    for n, stage in enumerate(data["trace"]):
        rms = stage["rms_mm"]
        xs = step + np.arange(len(rms))
        label = stage["stage"] + (
            f" from {data['start']}" if n == 0 and data["start"] is not None else ""
        )
        label = textwrap.fill(f"{label} ({len(rms) - 1} steps)", LEGEND_CHARS)  # in the margin
        ax.plot(xs, rms, "o-", ms=3, color=f"C{n % 10}", label=label)
        ax.axvline(step - 0.5, color="grey", lw=0.6, ls=":")
        step += len(rms)
    log_axis(ax)
    ax.set(xlabel="step: GA generation, then least-squares iteration",
           ylabel="RMS |measured − predicted|, mm")  # fmt: skip
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    set_title(ax, "convergence through every stage", loc="left", fontsize=10)
    save_figure(figure, path)
