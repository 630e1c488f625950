"""``study calibrate``'s fit: the model chosen and calibrated; what cross-validation refits."""

from __future__ import annotations

import argparse


def fit(args: argparse.Namespace, robot, measurements, settings, fitted=None):
    """Choose the model and calibrate: ``(result, extra report sections, factory)``.

    ``factory`` is what cross-validation refits (the report's ``cross_validation`` and
    σ_new's folds, both in :func:`study.cli._newmeasure.leftover_fit`, from one set of
    fold fits). ``fitted(result)``, if given, is called with the calibration before
    cross-validation, unless the map stage may still replace it
    (:func:`study.cli._newmeasure.may_revert`).
    """
    from study.calibration import model_for, split_rows

    from ._newmeasure import may_revert

    split = split_rows(len(measurements), settings.holdout, settings.seed)  # drawn once, here
    frame, tool = args.measurement_frame, args.tool_point
    model, choice = model_for(
        robot,
        measurements,
        args.model,
        frame,
        tool,
        split[0],
        args.seed,
        args.cv_repeats,
        args.model_choice,
    )
    if may_revert(args, choice):
        fitted = None
    return fit_chosen(args, robot, measurements, settings, split, model, choice, fitted)


def fit_chosen(args, robot, measurements, settings, split, model, choice, fitted=None):
    """:func:`fit` of the model ``model`` (and ``auto``'s ``choice``, or None) on ``split``."""
    from study.calibration import calibrate_model

    from ._drift import drift_section, drift_wrap, drifting
    from ._newmeasure import compliant_wrapper, with_harmonics

    wrap = with_harmonics(args.harmonics, compliant_wrapper(args, robot))
    if wrap is not None:
        model = wrap(model)
    drift = drift_wrap(args, measurements)  # outermost: the wrapped model at the mean
    if drift is not None:
        model = drift(model, measurements.subset(split[0]))
    # a compliant model (--compliance, or auto's choice) is fitted with its clipping
    result = calibrate_model(robot, measurements, settings, model, not args.quiet, split)
    if fitted is not None:
        fitted(result)
    extra = {}
    if choice is not None:
        extra["model_choice"] = choice
    factory = _factory(args, choice, wrap, drift and (lambda f: drifting(f, drift)))
    if drift_section(result) is not None:
        extra["drift"] = drift_section(result)
    return result, extra, factory


def _factory(args: argparse.Namespace, choice, wrap, drifting):
    """What cross-validation refits: the chosen (or named) model's factory, wrapped alike."""
    from study.calibration import model_for

    frame, tool = args.measurement_frame, args.tool_point
    factory = (
        (lambda r, m: model_for(r, m, args.model, frame, tool)[0])
        if choice is None
        else choice["factory"]
    )
    if wrap is not None:
        factory = _wrapped(factory, wrap)
    return factory if drifting is None else drifting(factory)


def _wrapped(factory, wrap):
    """A model factory whose models are wrapped by ``wrap``."""
    return lambda robot, measurements: wrap(factory(robot, measurements))
