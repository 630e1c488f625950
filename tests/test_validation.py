"""The config-table validator: unknown keys with a did-you-mean, types, ranges.

The validator words every config refusal of the project; these tests pin its messages
and check its type and range rules against plain Python predicates.
"""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from study.errors import ConfigError, MeasurementError, StudyError
from study.validation import (
    Field,
    check_keys,
    check_type,
    check_value,
    did_you_mean,
    is_number,
    type_name,
    type_ok,
    unknown_key,
)

DEVICE = ["noise_mm", "outlier_fraction", "outlier_mm", "poses"]


# --- unknown keys ---------------------------------------------------------------------
def test_an_unknown_key_names_the_nearest_one():
    with pytest.raises(ConfigError) as info:
        check_keys({"poses": 3, "nosie_mm": 0.1}, DEVICE, "study.toml [device]")
    assert str(info.value) == (
        "study.toml [device]: unknown key 'nosie_mm'; did you mean 'noise_mm'?"
    )


def test_an_unknown_key_with_nothing_near_lists_the_valid_keys_sorted():
    error = unknown_key("zzzzzz", ["poses", "noise_mm"], "f.toml")
    assert str(error) == "f.toml: unknown key 'zzzzzz'; valid keys: noise_mm, poses"


def test_the_error_class_and_the_separator_are_the_callers():
    error = unknown_key("focal", ["focal_px"], "[camera]", error=MeasurementError, sep=" ")
    assert isinstance(error, MeasurementError)
    assert str(error) == "[camera] unknown key 'focal'; did you mean 'focal_px'?"


def test_a_lower_cutoff_suggests_farther_keys():
    assert did_you_mean("pose", ["poses_count"]) == ""
    assert did_you_mean("pose", ["poses_count"], cutoff=0.5) == "; did you mean 'poses_count'?"


def test_known_keys_pass():
    check_keys({"poses": 1, "noise_mm": 0.0}, DEVICE, "f.toml")
    check_keys([], DEVICE, "f.toml")


KEY = st.text("abcdefgh_", min_size=1, max_size=8)


@given(st.lists(KEY, min_size=1, max_size=5, unique=True), KEY)
def test_an_unknown_key_is_refused_naming_it_and_a_valid_key_or_all(allowed, key):
    if key in allowed:
        check_keys({key: 1}, allowed, "f.toml [s]")
        return
    with pytest.raises(ConfigError) as info:
        check_keys({key: 1}, allowed, "f.toml [s]")
    head, hint = str(info.value).split("; ", 1)
    assert head == f"f.toml [s]: unknown key {key!r}"
    if hint.startswith("did you mean"):
        assert hint in {f"did you mean {k!r}?" for k in allowed}
    else:
        assert hint == "valid keys: " + ", ".join(sorted(allowed))


# --- types ------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("value", "kind", "ok"),
    [
        (1, int, True),
        (True, int, False),
        (1.0, int, False),
        (1, float, True),
        (1.5, float, True),
        (math.nan, float, False),
        (math.inf, float, False),
        (False, float, False),
        (True, bool, True),
        (1, bool, False),
        ("a", str, True),
        (1, str, False),
        ([1], list, True),
        ({}, dict, True),
        ([1], list[int], True),
        ({}, dict | None, True),
        (None, dict | None, True),
        (3, dict | None, False),
    ],
)
def test_type_rules(value, kind, ok):
    assert type_ok(value, kind) is ok


@given(st.one_of(st.integers(), st.floats(), st.booleans(), st.text(max_size=3), st.none()))
def test_type_ok_agrees_with_plain_predicates(value):
    plain_int = type(value) is int
    assert type_ok(value, int) is plain_int
    assert type_ok(value, bool) is (type(value) is bool)
    assert type_ok(value, float) is ((plain_int or type(value) is float) and math.isfinite(value))
    assert is_number(value) is (plain_int or type(value) is float)


def test_a_wrong_type_names_expected_and_found():
    with pytest.raises(ConfigError) as info:
        check_type("trials", "five", int, "study.toml [experiment]")
    assert (
        str(info.value) == "study.toml [experiment]: key 'trials': expected int, found str 'five'"
    )
    assert type_name(dict | None) == "dict | None"


# --- ranges ------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("field", "value", "expected"),
    [
        (Field(float, above=0), -1, "key 'k': expected a value > 0, found -1"),
        (Field(int, above=0, minimum=2), 0, "key 'k': expected a value > 0, found 0"),
        (Field(int, above=0, minimum=2), 1, "key 'k': expected at least 2, found 1"),
        (Field(float, minimum=0), -0.1, "key 'k': expected a value >= 0, found -0.1"),
        (Field(float, maximum=1000.0), 1e300, "key 'k': expected at most 1000, found 1e+300"),
        (Field(float, fraction=True), 1.5, "key 'k': expected a fraction in [0, 1], found 1.5"),
        (Field(str, choices=("ga", "lm")), "pso", "key 'k': expected one of ga, lm, found 'pso'"),
        (Field(int), 30.0, "key 'k': expected int, found float 30.0"),
    ],
)
def test_range_messages(field, value, expected):
    with pytest.raises(ConfigError) as info:
        check_value("k", value, field, "f.toml [s]")
    assert str(info.value) == f"f.toml [s]: {expected}"


@given(
    st.floats(allow_nan=False, allow_infinity=False, min_value=-1e6, max_value=1e6),
    st.floats(min_value=-10, max_value=10),
    st.floats(min_value=-10, max_value=10),
)
def test_a_value_passes_exactly_when_it_is_in_range(value, low, high):
    field = Field(float, minimum=low, maximum=high)
    inside = low <= value <= high
    try:
        check_value("k", value, field, "f.toml", error=MeasurementError)
    except MeasurementError as error:
        assert not inside, str(error)
        assert str(error).startswith("f.toml: key 'k': expected ")
    else:
        assert inside
    assert (Field(float, above=low).problem(value) is None) is (value > low)


def test_every_refusal_is_a_study_error_of_the_callers_class():
    for error in (ConfigError, MeasurementError):
        with pytest.raises(error):
            check_value("k", -1, Field(int, above=0), "f", error=error)
        assert issubclass(error, StudyError)
