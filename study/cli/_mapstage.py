"""``--model auto``'s stage 3 over every stage's choice: the map over S2, or over S1.

Stage 2 chooses S2 = S1 + a term (compliance, harmonics, a drift) over the geometric S1
without a map. The map can take the same residual the term took and more: judged only
over S2, it is never weighed over S1 (on the UR10's fitted half, dh+frame+tool+harmonics2
with its map 0.275 mm CV RMS against dh+frame+tool with its map 0.250). So where S2 is
not S1, ``calibrate``
also fits S1 (as it fits any choice), its map and its CV with the map on the same folds,
and the one rule chooses among S2, S2+map and S1+map
(:func:`study.calibration._auto.choose_map_stage`; justified on simulated cells by
``benchmarks/bench_map_stage.py``, docs/method.md, "The map over every stage's choice").
"""

from __future__ import annotations

from typing import Any

#: The suffix of a line with the residual map.
MAP = "+map"


def over_every_stage(args, robot, measurements, settings, chosen):
    """``chosen`` = (result, extra, factory, leftover) of S2, or S1's with its map.

    Adds the stage's lines and choice to the report's ``residual_map_choice`` and, where
    S1+map is chosen, ``S1+map`` to the model choice's stages.
    """
    from study.calibration._auto import choose_map_stage
    from study.models import model_family

    from ._calfit import fit_chosen
    from ._newmeasure import leftover_fit, may_revert

    result, extra, factory, leftover = chosen
    choice = extra.get("model_choice")
    if not may_revert(args, choice) or "residual_map_choice" not in leftover.sections:
        return chosen
    section = leftover.sections["residual_map_choice"]
    first = choice["stages"][0]
    candidates = model_family(robot).candidates(robot, args.measurement_frame, args.tool_point)
    split = (result.train_index, result.holdout_index)  # S2's, drawn once by fit
    train = measurements.subset(split[0])
    model = candidates[first](robot, train)
    # S1's own fit (model, x, figures), not S2's, under S1's name
    first_choice = choice | choice["first_fit"] | {"chosen": first, "factory": candidates[first]}
    first_choice["stages"] = [*choice["stages"], first + MAP]
    # the factory as fit_chosen wraps it (--compliance, --harmonics, --drift), as S2's was
    fitted = fit_chosen(args, robot, measurements, settings, split, model, first_choice)
    first_result, first_extra, first_factory = fitted
    line, done = _line(args, robot, train, first, first_result, first_factory)
    lines = [*section["lines"], line]
    winner = choose_map_stage(lines)
    section |= {"lines": lines, "chosen": winner["name"]}
    if winner["name"] != first + MAP:
        return chosen
    decided = {"keep": True, "lines": lines, "chosen": winner["name"]}
    first_leftover = leftover_fit(
        args, robot, measurements, first_result, first_factory, first, decided, done
    )
    return first_result, first_extra, first_factory, first_leftover


def _line(args, robot, train, name, result, factory) -> tuple[dict[str, Any], Any]:
    """The stage-1 choice's line with its map, and the ``MapCV`` behind it.

    Its CV is on the folds the stage-2 choice's had, fitted the same way
    (:class:`study.cli._newmeasure.MapCV`, used again if the line is chosen).
    """
    from study.calibration import FAST_SETTINGS, effective_parameters, fold_fits
    from study.calibration._auto import map_stage_lines

    from ._newmeasure import NEW_MEASUREMENT_FOLDS, MapCV, map_cv, report_folds

    k = min(NEW_MEASUREMENT_FOLDS, len(train))
    # refitted folds where leftover_fit refitted them (the report's --cv), else one step
    fits = None
    if report_folds(args, len(train)) == k:
        fits = fold_fits(robot, train, FAST_SETTINGS, factory, k, args.seed)
    fitted_map, inside, cv = map_cv(args, robot, train, result, factory, k, fits, True)
    line = map_stage_lines(name, effective_parameters(result), fitted_map, train.q, cv)[1]
    return line, MapCV(fits, fitted_map, inside, cv)
