"""The ``study`` command line."""

from ._main import (
    CV_MAX_ROWS,
    OneLineParser,
    build_parser,
    cmd_calibrate,
    cmd_check,
    cmd_compensate,
    cmd_predict,
    cmd_run,
    cmd_simulate,
    cmd_view,
    main,
)

__all__ = [
    "CV_MAX_ROWS",
    "OneLineParser",
    "build_parser",
    "cmd_calibrate",
    "cmd_check",
    "cmd_compensate",
    "cmd_predict",
    "cmd_run",
    "cmd_simulate",
    "cmd_view",
    "main",
]
