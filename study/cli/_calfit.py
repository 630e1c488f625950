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

    from ._newmeasure import with_harmonics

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
    wrap = with_harmonics(args.harmonics, _compliant_wrapper(args, robot))
    if wrap is not None:
        model = wrap(model)
    # a compliant model (--compliance, or auto's choice) is fitted with its clipping
    result = calibrate_model(robot, measurements, settings, model, progress=not args.quiet)
    if fitted is not None:
        fitted(result)
    extra = {}
    if choice is not None:
        extra["model_choice"] = choice
    factory = (
        (lambda r, m: model_for(r, m, args.model, frame, tool)[0])
        if choice is None
        else choice["factory"]
    )
    if wrap is not None:
        factory = _wrapped(factory, wrap)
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


def _compliant_wrapper(args: argparse.Namespace, robot):
    """With ``--compliance``: a function wrapping a model in a CompliantModel; else None.

    Raises:
        ConfigError: the robot's URDF carries no inertias (checked here, before any fit).
    """
    if not args.compliance:
        return None
    from study.kinematics import GravityModel, model_source
    from study.models import CompliantModel

    from ._parser import payload_com_m

    com = payload_com_m(args, robot)
    GravityModel(robot.model, robot.tool_frame_id, com, f"--compliance: {model_source(robot)}")
    return lambda model: model if hasattr(model, "compliance") else CompliantModel(model, com)


def _wrapped(factory, wrap):
    """A model factory whose models are wrapped by ``wrap``."""
    return lambda robot, measurements: wrap(factory(robot, measurements))
