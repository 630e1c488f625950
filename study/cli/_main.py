"""The ``study`` command line: the top parser and the error policy.

Error policy (every command): bad input gives one line on stderr naming the file and
the row, column or key, and exit status 2; a bug gives exit status 1 and its traceback
in a log file whose path is printed; Ctrl-C gives status 130 and no output (outputs
appear whole or not at all).
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import tempfile
import threading
import traceback
from pathlib import Path

from study.errors import StudyError

from . import (
    _calibrate,
    _check,
    _compensate,
    _help,
    _plan,
    _predict,
    _register,
    _run,
    _simulate,
    _view,
)
from ._parser import OneLineParser

#: The commands, in the order ``study --help`` lists them.
COMMANDS = (
    _run,
    _check,
    _plan,
    _simulate,
    _calibrate,
    _register,
    _compensate,
    _predict,
    _view,
    _help,
)


def _version() -> str:
    """The installed package's version (pyproject.toml's), or ``unknown`` from a bare checkout."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("study")
    except PackageNotFoundError:
        return "unknown"


class _VersionAction(argparse.Action):
    """``--version``: print ``study VERSION`` on stdout and exit, looked up only then.

    argparse's own ``version`` action takes its text when the parser is built: looking the
    installed version up (``importlib.metadata``) would cost every command some 0.02 s.
    """

    def __init__(self, option_strings: list[str], dest: str = argparse.SUPPRESS) -> None:
        super().__init__(option_strings, dest, default=argparse.SUPPRESS, nargs=0,
                         help="show program's version number and exit")  # fmt: skip

    def __call__(self, parser, namespace, values, option_string=None) -> None:  # noqa: D102
        print(f"study {_version()}")
        parser.exit()


def build_parser() -> argparse.ArgumentParser:
    """The ``study`` parser: one subparser per command, each setting ``func`` to its ``run``."""
    parser = OneLineParser(
        prog="study",
        description=(
            "Kinematic calibration of a serial arm from measured tool positions (the paper's GA, "
            "least squares, model choice, compensation, planning)."
        ),
    )
    parser.add_argument("--version", action=_VersionAction)
    sub = parser.add_subparsers(dest="command", required=True)
    for command in COMMANDS:
        command.add_parser(sub)
    return parser


def _commands(parser: argparse.ArgumentParser) -> dict:
    """The subcommands' parsers, by name."""
    return next(
        action.choices
        for action in parser._actions
        if isinstance(action, argparse._SubParsersAction)
    )


def _options(sub: argparse.ArgumentParser) -> list[str]:
    return [o for action in sub._actions for o in action.option_strings]


def _unknown_options(parser: argparse.ArgumentParser, argv: list[str]) -> list[str]:
    """The ``--words`` of ``argv`` that its command has no option for, with their values.

    Words its command abbreviates count as known.

    Found before parsing, so that a misspelt *required* option (``--measurments``) gets
    its did-you-mean rather than argparse's ``the following arguments are required``.
    """
    sub = _commands(parser).get(argv[0]) if argv else None
    if sub is None:
        return []
    options = _options(sub)
    words = argv[1 : argv.index("--")] if "--" in argv else argv[1:]
    unknown: list[str] = []
    inside = False  # among the values of an unknown option
    for word in words:
        if word.startswith("-") and not word[1:2].isdigit():
            inside = word.startswith("--") and not any(
                o.startswith(word.split("=")[0]) for o in options
            )
        if inside:
            unknown.append(word)
    return unknown


def _unrecognized(parser: argparse.ArgumentParser, command: str, extra: list[str]) -> None:
    """Exit 2 with ``study COMMAND: error: unrecognized arguments: ..`` and a close option."""
    import difflib

    sub = _commands(parser)[command]
    options = _options(sub)
    hints = [
        f"did you mean {close[0]!r}?"
        for word in extra
        if word.startswith("--")
        and (close := difflib.get_close_matches(word.split("=")[0], options, 1))
    ]
    sub.error(f"unrecognized arguments: {' '.join(extra)}" + "".join(f"; {h}" for h in hints))


def _bug_log(error: BaseException) -> Path:
    """Write ``error``'s traceback to a new temporary log file; return its path."""
    handle, name = tempfile.mkstemp(prefix="study-bug-", suffix=".log")
    with os.fdopen(handle, "w") as log:
        log.write("".join(traceback.format_exception(error)))
    return Path(name)


def _dispatch(args: argparse.Namespace) -> int:
    """Run the command; turn each kind of failure into its status and one line on stderr."""
    from study.export import _atomic as outputs

    try:
        status = int(args.func(args) or 0)
        if outputs.interrupt_requested():
            raise KeyboardInterrupt
        return status
    except StudyError as error:
        print(f"study {args.command}: error: {error}", file=sys.stderr)
        return error.exit_code
    except BrokenPipeError:  # e.g. `study check | head`
        sys.stderr = open(os.devnull, "w")  # noqa: SIM115 - nothing more can be printed
        return 0
    except KeyboardInterrupt:
        print(f"study {args.command}: interrupted; nothing was written", file=sys.stderr)
        return 130
    except Exception as error:  # a bug: keep the traceback, say where
        if outputs.interrupt_requested():  # a library swallowed the Ctrl-C, then failed
            print(f"study {args.command}: interrupted; nothing was written", file=sys.stderr)
            return 130
        log = _bug_log(error)
        print(
            f"study {args.command}: internal error ({type(error).__name__}: {error}); traceback in {log}",
            file=sys.stderr,
        )
        return 1


def _quiet_interrupts(hook):
    """An unraisable hook that drops the KeyboardInterrupt of a Ctrl-C landing in a callback.

    Python cannot raise from a weakref callback or a finaliser; it would print the
    interrupt's traceback there. The Ctrl-C is remembered all the same (the run then
    stops with status 130), so nothing needs printing; anything else goes to ``hook``.
    """

    def quiet(unraisable) -> None:
        if not isinstance(unraisable.exc_value, KeyboardInterrupt):
            hook(unraisable)

    return quiet


def main(argv: list[str] | None = None) -> int:
    """Run ``study`` with ``argv`` (default: the process's arguments).

    Returns:
        The exit status: 0, 2 (bad input, one line on stderr), 1 (a bug, its traceback
        in a log file), 130 (interrupted).
    """
    from study.viz import FigureProcess

    words = sys.argv[1:] if argv is None else list(argv)
    # `study calibrate` draws its figures in a second process, forked here, before the
    # parsers import the numerical stack, so that it imports matplotlib meanwhile
    with FigureProcess(background=None if words[:1] == ["calibrate"] else False) as drawer:
        return _main(argv, words, drawer)


def _main(argv: list[str] | None, words: list[str], drawer) -> int:
    """:func:`main`, with the process drawing the figures (``args.figure_process``)."""
    parser = build_parser()
    try:
        if unknown := _unknown_options(parser, words):
            _unrecognized(parser, words[0], unknown)
        args, extra = parser.parse_known_args(argv)
        if extra:  # said by the command's own parser: its name, its options, its help
            _unrecognized(parser, args.command, extra)
    except SystemExit as exit_:
        return int(exit_.code or 0)
    if "figure_process" in args:  # a command that draws figures (calibrate)
        args.figure_process = drawer
    from study.export import _atomic as outputs

    outputs.reset_interrupt()
    previous = signal.getsignal(signal.SIGINT)
    catch = (
        previous is signal.default_int_handler
        and threading.current_thread() is threading.main_thread()
    )
    unraisable = sys.unraisablehook
    if catch:  # remember a Ctrl-C even where a library swallows the KeyboardInterrupt
        signal.signal(signal.SIGINT, outputs.note_interrupt)
        sys.unraisablehook = _quiet_interrupts(unraisable)
    try:
        return _dispatch(args)
    finally:
        outputs.reset_interrupt()
        if catch:
            signal.signal(signal.SIGINT, previous)
            sys.unraisablehook = unraisable


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
