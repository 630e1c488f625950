"""``study calibrate``'s fit: the model chosen, calibrated and cross-validated."""

from __future__ import annotations

import argparse

#: Above this many training rows the k-fold residuals are left out of the report: held-out
#: rows and the noise estimate say enough, and k more fits would double the run time.
CV_MAX_ROWS = 1000


def fit(args: argparse.Namespace, robot, measurements, settings, fitted=None):
    """Choose the model, calibrate, cross-validate: ``(result, extra report sections, factory)``.

    ``fitted(result)``, if given, is called with the calibration before cross-validation.
    """
    from study.calibration import (
        FAST_SETTINGS,
        calibrate_model,
        kfold_residuals,
        model_for,
        split_rows,
    )

    from ._drift import drift_section, drift_wrap, drifting
    from ._newmeasure import compliant_wrapper, with_harmonics

    train, _ = split_rows(len(measurements), args.holdout, args.seed)
    frame, tool = args.measurement_frame, args.tool_point
    model, choice = model_for(
        robot,
        measurements,
        args.model,
        frame,
        tool,
        train,
        args.seed,
        args.cv_repeats,
        args.model_choice,
    )
    wrap = with_harmonics(args.harmonics, compliant_wrapper(args, robot))
    if wrap is not None:
        model = wrap(model)
    drift = drift_wrap(args, measurements)  # outermost: the wrapped model at the mean
    if drift is not None:
        model = drift(model, measurements.subset(train))
    # a compliant model (--compliance, or auto's choice) is fitted with its clipping
    result = calibrate_model(robot, measurements, settings, model, progress=not args.quiet)
    if fitted is not None:
        fitted(result)
    extra = {}
    if choice is not None:
        extra["model_choice"] = choice
    factory = _factory(args, choice, wrap, drift and (lambda f: drifting(f, drift)))
    if drift_section(result) is not None:
        extra["drift"] = drift_section(result)
    if args.cv > 1 and len(train) <= CV_MAX_ROWS:
        extra["cross_validation"] = kfold_residuals(
            robot,
            measurements.subset(train),
            FAST_SETTINGS,
            factory,
            k=min(args.cv, len(train)),
            seed=args.seed,
        )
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
