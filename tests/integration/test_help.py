"""``study help``: the shipped documentation, one page at a time; help texts point only there."""

from __future__ import annotations

import argparse
import re
from pathlib import Path

import pytest

from study.cli import build_parser, main
from study.resources import doc_topics, docs_dir

REPO = Path(__file__).resolve().parents[2]


def test_help_lists_every_page(capsys):
    assert main(["help"]) == 0
    listed = [line.split()[0] for line in capsys.readouterr().out.splitlines()[1:]]
    on_disk = sorted(p.stem for p in (REPO / "docs").glob("*.md"))
    on_disk += sorted(f"cli/{p.stem}" for p in (REPO / "docs" / "cli").glob("*.md"))
    assert listed == on_disk


@pytest.mark.parametrize("topic", ["measurements", "measurements.md", "cli/calibrate"])
def test_help_prints_the_page(capsys, topic):
    assert main(["help", topic]) == 0
    page = docs_dir() / (topic.removesuffix(".md") + ".md")
    assert capsys.readouterr().out == page.read_text(encoding="utf-8")


def _help_texts(parser: argparse.ArgumentParser):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                yield from _help_texts(sub)
        elif action.help:
            yield action.help
    yield parser.description or ""


def test_help_texts_point_only_to_what_the_user_has():
    """No option's help names a repository path (docs/...); a ``study help X`` names a page."""
    texts = list(_help_texts(build_parser()))
    assert not [t for t in texts if "docs/" in t or re.search(r"\w\.md\b", t)]
    pages = {m for t in texts for m in re.findall(r"study help ([\w/-]+)", t)}
    assert "measurements" in pages and pages <= set(doc_topics())


def test_version_prints_the_packages_version(capsys):
    """``study --version`` prints pyproject.toml's version, and exits 0."""
    import tomllib

    expected = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"study {expected['version']}"
