"""The real-data switch: an absent file skips a test, naming it and the folder, or fails it
under STUDY_REQUIRE_DATA=1 (as .ci/run sets); the ``data`` mark goes through the same place."""

from types import SimpleNamespace

import conftest
import helpers
import pytest

ABSENT = "no_such_measurements.csv"


def _item(*names):
    """A test item carrying ``@needs_data(*names)`` (what pytest_runtest_setup reads)."""
    mark = helpers.needs_data(*names).mark
    return SimpleNamespace(
        iter_markers=lambda name: iter([mark] if name == "data" else []),
        get_closest_marker=lambda name: None,
    )


def test_absent_file_skips_naming_file_and_folder(monkeypatch):
    monkeypatch.delenv(helpers.REQUIRE_DATA_ENV, raising=False)
    with pytest.raises(pytest.skip.Exception, match=ABSENT) as skipped:
        helpers.data_file(ABSENT)
    assert str(helpers.SHARED_DATA) in str(skipped.value)
    with pytest.raises(pytest.skip.Exception, match=ABSENT):
        conftest.pytest_runtest_setup(_item(ABSENT))


def test_absent_file_fails_under_require_data(monkeypatch):
    monkeypatch.setenv(helpers.REQUIRE_DATA_ENV, "1")
    with pytest.raises(pytest.fail.Exception, match=f"{ABSENT}.*{helpers.REQUIRE_DATA_ENV}=1"):
        helpers.data_file(ABSENT)
    with pytest.raises(pytest.fail.Exception, match=ABSENT):
        conftest.pytest_runtest_setup(_item(ABSENT))


def test_present_files_pass_through(monkeypatch, tmp_path):
    monkeypatch.setenv(helpers.REQUIRE_DATA_ENV, "1")
    monkeypatch.setattr(helpers, "SHARED_DATA", tmp_path)
    (tmp_path / "here.csv").write_text("q1\n")
    assert helpers.data_file("here.csv") == tmp_path / "here.csv"
    conftest.pytest_runtest_setup(_item("here.csv"))


def test_ci_sets_the_switch():
    text = (helpers.REPO / ".ci" / "run").read_text(encoding="utf-8")
    assert f"export {helpers.REQUIRE_DATA_ENV}=1" in text
