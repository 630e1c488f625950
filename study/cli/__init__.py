"""The ``study`` command line: a parser per command, each command a thin ``run(args)``."""

from ._calibrate import run as cmd_calibrate
from ._check import run as cmd_check
from ._compensate import run as cmd_compensate
from ._help import run as cmd_help
from ._main import build_parser, main
from ._newmeasure import CV_MAX_ROWS
from ._parser import OneLineParser
from ._plan import run as cmd_plan
from ._predict import run as cmd_predict
from ._register import run as cmd_register
from ._run import run as cmd_run
from ._simulate import run as cmd_simulate
from ._view import run as cmd_view

__all__ = [
    "CV_MAX_ROWS",
    "OneLineParser",
    "build_parser",
    "cmd_calibrate",
    "cmd_check",
    "cmd_compensate",
    "cmd_help",
    "cmd_plan",
    "cmd_predict",
    "cmd_register",
    "cmd_run",
    "cmd_simulate",
    "cmd_view",
    "main",
]
