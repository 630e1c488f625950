"""``--model auto``: one candidate family and one rule for every arm (``staged``, the default).

The candidates, in stages, each judged on the training rows only by the one rule
:data:`AUTO_RULE`:

1. the geometric candidates: a D-H arm's (:data:`study.models.CANDIDATES` with an unknown
   frame, else ``dh`` and ``complete``) or a serial arm's
   (:func:`study.models.serial_candidates` without compliance);
2. the stage-1 choice G against G with each non-geometric term: G+compliance (the
   joints' compliances under gravity, where the URDF carries inertias, UR arms
   included: a serial arm's from its own registry, a D-H arm's a
   :class:`study.models.CompliantModel` wrapper), G+harmonicsK with K =
   :data:`HARMONIC_ORDERS` harmonics of each joint's angle
   (:class:`study.models.HarmonicModel`), G+compliance+harmonics2, and, only where
   the training rows carry a temperature_c or time_s column, G+drift_temperature /
   G+drift_time (:class:`study.models.DriftModel`);
3. the residual map (``calibrate``'s final stage, :func:`choose_map_stage`): the same
   rule among the stage-2 choice S2, S2 with the map and, where stage 2 added a term to
   the stage-1 choice S1, S1 with the map (:mod:`study.cli._mapstage`); with S2's two
   lines alone it is :func:`keep_residual_map`'s decision.

Within each stage the rule keeps the simplest candidate the data support: the fewest
fitted parameters within one standard error of the lowest 5-fold CV RMS (one-SE), the
folds' fits one Gauss-Newton step from the fit on every training row
(:mod:`study.calibration._fastcv`: one fit per candidate, not five per fold
assignment). Why one-SE and not AICc, and why one-step folds: docs/method.md, "One rule
for ``--model auto``" (simulated cells with known geometric, harmonic and compliant
truths: AICc chose 4 harmonics under a prior where the truth had 2, at 2.5-2.9 times the
best candidate's fresh-row error; the one-step folds choose as the refitted ones).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from study.errors import IdentificationError
from study.kinematics import Robot
from study.models import COMPLIANT, KinematicModel

from ._fastcv import STEP_RULE
from ._information import AICC_SUPPORT, aicc
from ._stats import rms_standard_error
from ._types import Factories, ModelFactory

if TYPE_CHECKING:
    from study.measurements import Measurements

    from ._residual_map import ResidualMap

#: :func:`study.calibration.choose_model`, as the staged rule calls it.
Chooser = Callable[..., dict[str, Any]]

#: The one rule of ``--model auto`` for every arm: one-SE on one-step k-fold CV
#: (``"one_se"``: the same on refitted folds, the reference it is checked against).
AUTO_RULE = STEP_RULE
#: The ``--model-choice`` value of the staged rule (the default of ``--model auto``).
STAGED = "staged"
#: The harmonic orders of stage 2 (K: harmonics 1..K of each joint's angle).
HARMONIC_ORDERS = (2, 4)
#: A choice's keys that are its chosen candidate's fit on every training row.
FIT_KEYS = ("model", "x", "n_fitted", "train_rms_mm", "noise_mm_per_axis")


def harmonic_factory(factory: ModelFactory, order: int) -> ModelFactory:
    """``factory``'s models with K = ``order`` joint harmonics (inside any compliance)."""
    from study.models import CompliantModel, HarmonicModel

    def build(robot: Robot, measurements: Measurements) -> KinematicModel:
        model = factory(robot, measurements)
        if isinstance(model, CompliantModel):  # harmonics of the encoder angle, then the twist
            return CompliantModel(
                HarmonicModel(model.base, order), model.com_in_tool_m, model.fixed, model.unloaded
            )
        return HarmonicModel(model, order)

    return build


def geometric(candidates: Factories) -> Factories:
    """Stage 1's candidates: those without compliance."""
    return {name: f for name, f in candidates.items() if not name.endswith(COMPLIANT)}


def term_candidates(name: str, candidates: Factories) -> Factories:
    """Stage 2's candidates: the geometric choice ``name`` with each non-geometric term.

    ``name``, ``name+compliance`` (when ``candidates`` has it), and each with K =
    :data:`HARMONIC_ORDERS` harmonics (K > 2 without compliance, to save fits).
    """
    base = {name: candidates[name]}
    if name + COMPLIANT in candidates:
        base[name + COMPLIANT] = candidates[name + COMPLIANT]
    out = dict(base)
    for label, factory in base.items():
        for k in HARMONIC_ORDERS:
            if k == HARMONIC_ORDERS[0] or label == name:
                out[f"{label}+harmonics{k}"] = harmonic_factory(factory, k)
    return out


def drift_candidates(name: str, candidates: Factories, rows: Measurements) -> Factories:
    """``name+drift_temperature`` / ``name+drift_time``, where the rows' column varies.

    :class:`study.models.DriftModel`, its reference each fold's mean; none for a file
    without a ``temperature_c`` or ``time_s`` column.
    """
    from study.models import DRIFT_OPTIONS, DriftModel

    def drift_factory(factory: ModelFactory, variable: str) -> ModelFactory:
        def build(robot: Robot, measurements: Measurements) -> KinematicModel:
            return DriftModel.on_rows(factory(robot, measurements), variable, measurements)

        return build

    columns = {"temperature_c": rows.temperature_c, "time_s": rows.time_s}
    out: Factories = {}
    for word, variable in DRIFT_OPTIONS.items():
        values = columns[variable]
        if values is not None and np.ptp(values) > 0:
            out[f"{name}+drift_{word}"] = drift_factory(candidates[name], variable)
    return out


def staged_choice(
    robot: Robot, rows: Measurements, candidates: Factories, choose: Chooser, **options: Any
) -> dict[str, Any]:
    """Stages 1 and 2 of the module docstring, each by ``choose`` with the same options.

    Args:
        robot: the robot.
        rows: the training rows.
        candidates: the geometric candidates and their ``NAME+compliance`` variants.
        choose: :func:`study.calibration.choose_model`.
        options: its ``k``, ``seed``, ``rule``, ``repeats``.

    Returns:
        The final choice: the stage-2 result, its ``table`` the stage-1 rows then the
        stage-2 candidates', with ``stages`` (the names chosen at each stage) and
        ``first_fit``: the stage-1 choice's :data:`FIT_KEYS` (stage 3 may take it back).
    """
    first = choose(robot, rows, geometric(candidates), **options)
    name = first["chosen"]
    if name == "nominal":  # nothing fitted: no joint to carry the terms
        return first | {"stages": [name]}
    terms = term_candidates(name, candidates) | drift_candidates(name, candidates, rows)
    second = choose(robot, rows, terms, **options)
    known = {row["name"] for row in first["table"]}
    table = first["table"] + [row for row in second["table"] if row["name"] not in known]
    first_fit = {key: first[key] for key in FIT_KEYS}
    return second | {"table": table, "stages": [name, second["chosen"]], "first_fit": first_fit}


def compliance_choice(
    robot: Robot, rows: Measurements, candidates: Factories, choose: Chooser, **options: Any
) -> dict[str, Any]:
    """A D-H arm's ``auto`` under a named single-stage rule: G, then G or G+compliance.

    Stage 1 chooses among the geometric candidates; where ``candidates`` holds the
    choice's ``G+compliance`` (the links have inertias), the same rule then judges G's
    row against G+compliance's (one more fit: only the chosen geometry's compliant
    variant is fitted, not every one's; docs/method.md, "Joint compliance in the D-H
    family's auto").

    Args:
        robot: the robot.
        rows: the training rows.
        candidates: the geometric candidates and their ``NAME+compliance`` variants.
        choose: :func:`study.calibration.choose_model`.
        options: its ``k``, ``seed``, ``rule``, ``repeats``.

    Returns:
        The choice, its ``table`` the stage-1 rows then G+compliance's, with ``stages``.
    """
    from ._selection import _select

    first = choose(robot, rows, geometric(candidates), **options)
    name = first["chosen"]
    label = name + COMPLIANT
    if label not in candidates:
        return first | {"stages": [name]}
    try:
        second = choose(robot, rows, {label: candidates[label]}, **options)
    except IdentificationError:  # the compliant variant could not be fitted: G stays
        return first | {"stages": [name, name]}
    pair = [row for row in first["table"] if row["name"] == name] + second["table"]
    winner = _select(pair, options["rule"])["name"]
    chosen = second if winner == label else first
    return chosen | {"table": first["table"] + second["table"], "stages": [name, winner]}


def map_parameters(fitted: ResidualMap, q: np.ndarray) -> float:
    """The residual map's effective number of parameters on its rows: 3 · tr(H).

    H = K_f (K_f + σ_n² I)⁻¹, the GP's smoother on the standardised outputs (the same
    for the three axes), K_f the latent kernel at the training rows.
    """
    from ._residual_map import _kernel, features

    phi = features(q, fitted.n_joints)
    latent = _kernel(fitted.constant, fitted.length_scales, None)(phi)
    eigen = np.clip(np.linalg.eigvalsh(latent), 0.0, None)
    return 3.0 * float(np.sum(eigen / (eigen + fitted.noise)))


def keep_residual_map(
    rule: str,
    residual_m: np.ndarray,
    p_model: float,
    fitted: ResidualMap,
    q: np.ndarray,
    cv: dict[str, Any],
) -> dict[str, Any]:
    """Stage 3: whether the rule prefers the model with the residual map to it without.

    ``aicc`` (and ``gcv``): the in-sample AICc of the residuals after the map, with the
    map's effective parameters (:func:`map_parameters`) added to the model's, must be more
    than 2 below the model's alone. ``one_se`` (and ``min``): as the other stages judge,
    the CV RMS without the map must lie beyond one standard error (of the CV RMS with
    it) of the k-fold CV RMS with the map (hyperparameters fixed from the fit on every
    training row, so the folds' maps are a little optimistic).

    Args:
        rule: the rule.
        residual_m: (N, 3) the chosen model's in-sample residuals on the training rows.
        p_model: its effective number of parameters.
        fitted: the map fitted on those residuals.
        q: (N, n) the rows' joint angles.
        cv: :func:`study.calibration.cv_residuals` with the map.

    Returns:
        ``{"rule", "keep", "without", "with"}`` (the two figures the rule compared).
    """
    if rule in ("aicc", "gcv"):
        mean, _ = fitted.predict(q)
        p_map = map_parameters(fitted, q)
        without = aicc(residual_m, p_model)
        with_map = aicc(residual_m - mean, p_model + p_map)
        keep = math.isfinite(with_map) and with_map < without - AICC_SUPPORT
        figures = {"aicc_without": without, "aicc_with": with_map, "map_parameters": p_map}
    else:
        # as stages 1 and 2 judge: the simpler (no map) unless it is beyond one standard
        # error of the CV RMS with the map (delta method, as repeated_kfold's)
        without, _ = rms_standard_error(np.sum(np.square(cv["residual_m"]), axis=1))
        with_map, se = rms_standard_error(np.sum(np.square(cv["map_residual_m"]), axis=1))
        keep = with_map + se < without
        figures = {
            "cv_rms_mm_without": without * 1e3,
            "cv_rms_mm_with": with_map * 1e3,
            "cv_rms_se_mm_with": se * 1e3,
        }
    return {"rule": rule, "keep": bool(keep), **figures}


def map_stage_lines(
    name: str, p_model: float, fitted: ResidualMap, q: np.ndarray, cv: dict[str, Any]
) -> list[dict[str, Any]]:
    """The two lines of stage 3 for one parametric choice: ``name`` and ``name+map``.

    Args:
        name: the parametric choice.
        p_model: its effective number of parameters.
        fitted: the map fitted on its training residuals.
        q: (N, n) the rows' joint angles.
        cv: :func:`study.calibration.cv_residuals` of ``name`` with the map.

    Returns:
        ``[{"name", "parameters", "cv_rms_mm", "cv_rms_se_mm"}, ...]``, without then with
        the map (its effective parameters :func:`map_parameters` added to the model's).
    """
    lines = []
    for key, suffix, extra in (("residual_m", "", 0.0), ("map_residual_m", "+map", None)):
        rms, se = rms_standard_error(np.sum(np.square(cv[key]), axis=1))
        p = p_model + (map_parameters(fitted, q) if extra is None else extra)
        lines.append(
            {
                "name": name + suffix,
                "parameters": p,
                "cv_rms_mm": rms * 1e3,
                "cv_rms_se_mm": se * 1e3,
            }
        )
    return lines


def choose_map_stage(lines: list[dict[str, Any]]) -> dict[str, Any]:
    """Stage 3 by the one rule: the fewest effective parameters within one SE of the lowest CV RMS.

    ``lines``: the stage-2 choice without and with its map and, where stage 2 added a
    term to the stage-1 choice, the stage-1 choice with its map (:func:`map_stage_lines`,
    on the same folds). With the stage-2 choice's two lines alone this is
    :func:`keep_residual_map`'s one-SE decision; the stage-1 line keeps a map from being
    weighed only over a term it may do without (docs/method.md, "The map over every
    stage's choice").

    Returns:
        The chosen line.
    """
    best = min(lines, key=lambda line: line["cv_rms_mm"])
    limit = best["cv_rms_mm"] + best["cv_rms_se_mm"]
    within = [line for line in lines if line["cv_rms_mm"] <= limit]
    return min(within, key=lambda line: (line["parameters"], line["cv_rms_mm"]))
