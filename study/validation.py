"""One validator for config tables: unknown keys with a did-you-mean, types, ranges.

Every config file of the project (the study TOML, its ``[camera]`` section, a robot
description, a column mapping) is a TOML table read into a frozen dataclass. This module
is the one place that decides whether a key is known, a value of the right type and in
range, and that words the refusal: one line, naming the file and section (``where``),
the key, what was expected and what was found::

    study.toml [device]: unknown key 'nosie_mm'; did you mean 'noise_mm'?
    study.toml [experiment]: key 'trials': expected int, found str 'five'
    study.toml [ga]: key 'population': expected at least 2, found 1

The error class is the caller's (:class:`~study.errors.ConfigError` by default, a
:class:`~study.errors.MeasurementError` for a column mapping).

Example:
    >>> from study.validation import Field, check_keys, check_value
    >>> check_keys({"nosie_mm": 0.1}, ["noise_mm", "poses"], "study.toml [device]")
    Traceback (most recent call last):
    ...
    study.errors.ConfigError: study.toml [device]: unknown key 'nosie_mm'; did you mean 'noise_mm'?
    >>> check_value("poses", 0, Field(int, above=0), "study.toml [device]")
    Traceback (most recent call last):
    ...
    study.errors.ConfigError: study.toml [device]: key 'poses': expected a value > 0, found 0
"""

from __future__ import annotations

import difflib
import math
import types
import typing
from collections.abc import Iterable
from dataclasses import dataclass

from study.errors import ConfigError, StudyError

__all__ = [
    "CUTOFF",
    "Field",
    "check_keys",
    "check_type",
    "check_value",
    "did_you_mean",
    "is_number",
    "type_name",
    "type_ok",
    "unknown_key",
]

CUTOFF = 0.6
"""Smallest similarity (``difflib`` ratio, 0..1) of a suggested key to the unknown one."""

ErrorType = type[StudyError]


def did_you_mean(word: str, choices: Iterable[str], *, cutoff: float = CUTOFF) -> str:
    """``"; did you mean 'x'?"`` for the choice nearest to ``word``, or ``""`` if none is near.

    Args:
        word: the unknown word as found.
        choices: the valid words.
        cutoff: smallest similarity in [0, 1] for a suggestion (``difflib`` ratio).

    Returns:
        The hint, to append to a message.
    """
    near = difflib.get_close_matches(word, sorted(choices), n=1, cutoff=cutoff)
    return f"; did you mean {near[0]!r}?" if near else ""


def unknown_key(
    key: object,
    allowed: Iterable[str],
    where: str,
    *,
    error: ErrorType = ConfigError,
    cutoff: float = CUTOFF,
    sep: str = ": ",
) -> StudyError:
    """The error for an unknown key: the nearest valid key, or else all of them.

    Args:
        key: the key as found.
        allowed: the valid keys.
        where: the file and section, e.g. ``"study.toml [device]"``.
        error: the error class to return.
        cutoff: smallest similarity for a suggestion (see :func:`did_you_mean`).
        sep: what joins ``where`` and the message.

    Returns:
        ``error("<where>: unknown key 'k'; did you mean 'x'?")``, or with
        ``"; valid keys: a, b, c"`` when no key is near.
    """
    allowed = sorted(allowed)
    hint = did_you_mean(str(key), allowed, cutoff=cutoff)
    hint = hint or f"; valid keys: {', '.join(allowed)}"
    return error(f"{where}{sep}unknown key {key!r}{hint}")


def check_keys(
    table: Iterable[object],
    allowed: Iterable[str],
    where: str,
    *,
    error: ErrorType = ConfigError,
    cutoff: float = CUTOFF,
    sep: str = ": ",
) -> None:
    """Refuse the first key of ``table`` that is not in ``allowed`` (see :func:`unknown_key`).

    Args:
        table: a mapping (its keys are checked) or any iterable of keys.
        allowed: the valid keys.
        where: the file and section.
        error: the error class to raise.
        cutoff: smallest similarity for a suggestion.
        sep: what joins ``where`` and the message.

    Raises:
        StudyError: of class ``error``, for the first unknown key.
    """
    allowed = set(allowed)
    for key in table:
        if key not in allowed:
            raise unknown_key(key, allowed, where, error=error, cutoff=cutoff, sep=sep)


def is_number(value: object) -> bool:
    """Whether ``value`` is an int or a float (a bool is not a number here; NaN is)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def type_ok(value: object, kind: object) -> bool:
    """Whether ``value`` is of ``kind`` as a TOML value.

    A bool is no int; an int is a float; a float must be finite; a generic alias
    (``list[str]``) or a union (``dict | None``) checks its origin type(s) only.

    Args:
        value: the value as read.
        kind: ``bool``, ``int``, ``float``, ``str`` or any type or type hint.

    Returns:
        True if the value fits.
    """
    if kind is bool:
        return isinstance(value, bool)
    if kind is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if kind is float:
        return is_number(value) and math.isfinite(value)
    if kind is str:
        return isinstance(value, str)
    origin = typing.get_origin(kind)
    if origin in (typing.Union, types.UnionType):
        return any(type_ok(value, arm) for arm in typing.get_args(kind))
    if kind is type(None):
        return value is None
    return isinstance(value, origin or kind)


def type_name(kind: object) -> str:
    """The name of a kind for a message: ``int``, ``float``, ``dict | None``."""
    return getattr(kind, "__name__", str(kind))


def check_type(
    key: str, value: object, kind: object, where: str, *, error: ErrorType = ConfigError
) -> None:
    """Refuse a value that is not of ``kind`` (see :func:`type_ok`).

    Args:
        key: the key, for the message.
        value: the value as read.
        kind: the expected kind.
        where: the file and section.
        error: the error class to raise.

    Raises:
        StudyError: ``"<where>: key 'k': expected int, found str 'five'"``.
    """
    if not type_ok(value, kind):
        raise error(
            f"{where}: key {key!r}: expected {type_name(kind)}, "
            f"found {type(value).__name__} {value!r}"
        )


@dataclass(frozen=True)
class Field:
    """What a key's value must be: a kind and, for numbers, a range; or a choice.

    Attributes:
        kind: the expected kind (see :func:`type_ok`).
        above: the value must be greater than this (``above=0``: positive).
        minimum: the value must be at least this (``minimum=0``: non-negative).
        maximum: the value must be at most this.
        fraction: the value must lie in [0, 1].
        choices: the value must be one of these.
    """

    kind: object = float
    above: float | None = None
    minimum: float | None = None
    maximum: float | None = None
    fraction: bool = False
    choices: tuple | None = None

    def problem(self, value: object) -> str | None:
        """What is wrong with a value of the right kind (``"expected ..."``), or None."""
        if self.above is not None and not value > self.above:
            return f"expected a value > {self.above:g}"
        if self.minimum is not None and not value >= self.minimum:
            if self.minimum == 0:
                return "expected a value >= 0"
            return f"expected at least {self.minimum:g}"
        if self.maximum is not None and not value <= self.maximum:
            return f"expected at most {self.maximum:g}"
        if self.fraction and not 0 <= value <= 1:
            return "expected a fraction in [0, 1]"
        if self.choices is not None and value not in self.choices:
            return f"expected one of {', '.join(map(str, self.choices))}"
        return None


def check_value(
    key: str, value: object, field: Field, where: str, *, error: ErrorType = ConfigError
) -> None:
    """Refuse a value of the wrong kind or out of the field's range.

    Args:
        key: the key, for the message.
        value: the value as read.
        field: what the value must be.
        where: the file and section, e.g. ``"study.toml [ga]"``.
        error: the error class to raise.

    Raises:
        StudyError: ``"<where>: key 'k': expected ..., found <value>"``.
    """
    check_type(key, value, field.kind, where, error=error)
    problem = field.problem(value)
    if problem is not None:
        raise error(f"{where}: key {key!r}: {problem}, found {value!r}")
