"""Exploration: a Gaussian prior on the UR5 grid's harmonics, in-grid CV and at the edges.

    python benchmarks/bench_harmonic_prior.py [--orders 2,4] [--sigmas-mrad 0.5,2,8]
        [--weightings fixed,data] [--joints 1,2,3,4,5,6] [--parts cv,edge] [--seed 0]

Scratch, not a feature: nothing in ``study`` is changed. The model is
``complete+frame+tool`` with K harmonics of every joint (:func:`harmonic_factory`), fitted
by the MAP path (:func:`study.calibration.map_stage`) with the harmonics' prior σ_h and a
flat (inf) prior on every base parameter (D-H, frame, marker). The prior is weighed against
σ_n per axis: ``fixed`` = :data:`study.calibration._map.MAP_NOISE_M` (1 mm), ``data`` = the
rigid ``complete+frame+tool`` fit's residual RMS per axis on the whole grid (patched into
``_map.MAP_NOISE_M`` for those fits). Baselines: K = 0 and unregularised K (LM with
the harmonics' least-squares prior switched off, :func:`bench_edges.free_harmonics`: the
``--model auto`` path before that prior). Printed, per configuration: the 5-fold CV (seeded folds from
:func:`study.calibration.fold_indices`, each fold refitted from its own training rows,
pooled held-out errors: RMS and mean |e|, mm), the largest |amplitude| of the full-grid
fit (mrad), and the edge RMS per joint exactly as ``bench_edges.py`` computes it (inner
10-90 % of q_j fitted, the other 200 rows judged).
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from bench_edges import LM, free_harmonics, inner_rows, load_grid  # the same file, fit, split

from study.calibration import _map, calibrate_model, fold_indices, model_inputs
from study.calibration._auto import harmonic_factory
from study.models import HarmonicModel


class PriorHarmonic(HarmonicModel):
    """HarmonicModel whose harmonics carry a prior σ_h and whose base is flat (inf)."""

    sigma_h: float = 2e-3

    def own_prior_sigma(self) -> np.ndarray:
        return np.full(self.n - self.n_base, self.sigma_h)

    def map_sigma(self) -> np.ndarray | None:
        return np.r_[np.full(self.n_base, np.inf), self.own_prior_sigma()]


def prior_factory(base, order: int, sigma_h: float):
    def build(robot, measurements):
        model = PriorHarmonic(base(robot, measurements), order)
        model.sigma_h = sigma_h
        return model

    return build


def fit_predict(robot, train, test, factory, noise_m: float):
    """Fit on ``train`` (MAP noise ``noise_m``), the errors (m) on ``test`` and the fit."""
    _map.MAP_NOISE_M = noise_m
    result = calibrate_model(robot, train, LM, factory(robot, train))
    model, x = result.model, result.x
    error = model.positions(model_inputs(model, test), x) - test.positions_m
    return error, result


def stats_mm(error: np.ndarray) -> tuple[float, float]:
    norm = np.linalg.norm(error, axis=1)
    return float(np.sqrt(np.mean(norm**2))) * 1e3, float(np.mean(norm)) * 1e3


def cv(robot, rows, factory, noise_m, seed):
    errors = []
    for fold in fold_indices(len(rows), 5, seed):
        train = rows.subset(np.setdiff1d(np.arange(len(rows)), fold))
        errors.append(fit_predict(robot, train, rows.subset(fold), factory, noise_m)[0])
    return stats_mm(np.vstack(errors))


def edges(robot, rows, factory, noise_m, joints):
    out = []
    for j in joints:
        inside = inner_rows(rows.q[:, j])
        train, edge = rows.subset(np.flatnonzero(inside)), rows.subset(np.flatnonzero(~inside))
        out.append(stats_mm(fit_predict(robot, train, edge, factory, noise_m)[0])[0])
    return out


def configs(pool, orders, sigmas, weightings, noise_data, data_sigmas):
    base = pool["complete+frame+tool"]
    yield "K=0 rigid", base, 1e-3
    for k in orders:
        yield f"K={k} free", harmonic_factory(base, k), 1e-3
        for w in weightings:
            noise = 1e-3 if w == "fixed" else noise_data
            for s in sigmas if w == "fixed" else data_sigmas:
                yield f"K={k} s_h={s:g}mrad {w}", prior_factory(base, k, s * 1e-3), noise


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--orders", default="2,4")
    p.add_argument("--sigmas-mrad", default="0.5,2,8")
    p.add_argument("--weightings", default="fixed,data")
    p.add_argument(
        "--data-sigmas-mrad",
        default="2,8",
        help="sigma_h under 'data' (0.5 there ~ 8 under 'fixed': same ratio)",
    )
    p.add_argument("--joints", default="1,2,3,4,5,6")
    p.add_argument("--parts", default="cv,edge")
    p.add_argument("--only", default="", help="substring: run only configurations containing it")
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args()
    free_harmonics()  # the LM baselines unregularised, as the exploration ran
    grid = load_grid()
    if grid is None:
        return 0
    robot, rows, pool = grid
    rigid, _ = fit_predict(robot, rows, rows, pool["complete+frame+tool"], 1e-3)
    noise_data = float(np.sqrt(np.mean(rigid**2)))
    print(
        f"data: {rows.source} ({len(rows)} rows); rigid residual RMS per axis "
        f"{noise_data * 1e3:.4f} mm (sigma_n for 'data')"
    )
    joints = [int(v) - 1 for v in a.joints.split(",")]
    parts = a.parts.split(",")
    orders = [int(v) for v in a.orders.split(",")]
    sigmas = [float(v) for v in a.sigmas_mrad.split(",")]
    print(
        "| config | s_h/s_n rad/m | nfev | train RMS | max |amp| mrad | CV RMS | CV mean | "
        + " | ".join(f"edge j{j + 1}" for j in joints)
        + " | cpu s |"
    )
    for label, factory, noise in configs(
        pool,
        orders,
        sigmas,
        a.weightings.split(","),
        noise_data,
        [float(v) for v in a.data_sigmas_mrad.split(",")],
    ):
        if a.only and a.only not in label:
            continue
        clock = time.process_time()
        error, result = fit_predict(robot, rows, rows, factory, noise)
        model = result.model
        amp = np.abs(result.x[model.n_base :]) if isinstance(model, HarmonicModel) else np.zeros(1)
        ratio = (model.sigma_h / noise) if isinstance(model, PriorHarmonic) else math.inf
        nfev = (result.lm or {}).get("nfev", "-")
        line = [
            label,
            f"{ratio:.3g}",
            str(nfev),
            f"{stats_mm(error)[0]:.4f}",
            f"{amp.max() * 1e3:.3g}",
        ]
        if "cv" in parts:
            line += [f"{v:.4f}" for v in cv(robot, rows, factory, noise, a.seed)]
        else:
            line += ["-", "-"]
        if "edge" in parts:
            line += [f"{v:.4f}" for v in edges(robot, rows, factory, noise, joints)]
        line.append(f"{time.process_time() - clock:.0f}")
        print("| " + " | ".join(line) + " |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
