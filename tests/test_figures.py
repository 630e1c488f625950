"""The README's results table prints what ``docs/figures.json`` holds, to the digits shown.

Each row of the table between ``<!-- results:start -->`` and ``<!-- results:end -->`` ends
with ``<!-- figures: COLUMN=KEY[,KEY...] -->``: the numbers of that cell (0-based column),
left to right, are the entries ``figure.value`` of ``docs/figures.json``, rounded to as many
decimals as the cell prints. ``python benchmarks/figures.py`` rewrites the file; a number
typed by hand, or one the code has moved, fails here.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
FIGURES = ROOT / "docs" / "figures.json"
NUMBER = re.compile(r"-?\d+\.\d+|-?\d+")
TAG = re.compile(r"<!-- figures: (.*?) -->")


def results_rows(text: str) -> list[tuple[list[str], dict[int, list[str]]]]:
    """The results table's rows: their cells and, per column, the figure keys of its numbers."""
    block = text.split("<!-- results:start -->", 1)[1].split("<!-- results:end -->", 1)[0]
    rows = []
    for line in block.strip().splitlines():
        tag = TAG.search(line)
        if tag is None:
            continue
        row = line[: tag.start()].strip().strip("|")
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", row)]  # an escaped \| stays in its cell
        keys = {}
        for part in tag.group(1).split():
            column, names = part.split("=", 1)
            keys[int(column)] = names.split(",")
        rows.append((cells, keys))
    return rows


def lookup(figures: dict, key: str) -> float:
    figure, value = key.split(".", 1)
    return float(figures[figure]["values"][value])


def check_cell(cell: str, keys: list[str], figures: dict) -> list[str]:
    """Mismatches between a cell's printed numbers and the figures it names."""
    shown = NUMBER.findall(cell.replace("*", ""))
    if len(shown) < len(keys):
        return [f"cell {cell!r} prints {len(shown)} numbers for {len(keys)} figures"]
    problems = []
    for text, key in zip(shown, keys, strict=False):
        decimals = len(text.split(".")[1]) if "." in text else 0
        expected = f"{lookup(figures, key):.{decimals}f}"
        if text != expected:
            problems.append(f"{key}: README prints {text}, figures.json gives {expected}")
    return problems


def test_every_results_row_names_its_figures():
    rows = results_rows(README.read_text(encoding="utf-8"))
    assert len(rows) >= 4
    assert all(keys for _, keys in rows)


def test_the_readme_numbers_equal_figures_json():
    figures = json.loads(FIGURES.read_text(encoding="utf-8"))
    problems = []
    for cells, keys in results_rows(README.read_text(encoding="utf-8")):
        for column, names in keys.items():
            problems += check_cell(cells[column], names, figures)
    assert not problems, "; ".join(problems)


def test_a_number_typed_by_hand_fails():
    figures = {"t": {"values": {"a": 0.04715, "b": 3.9678}}}
    assert check_cell("0.047 / 3.968", ["t.a", "t.b"], figures) == []
    assert check_cell("0.048 / 3.968", ["t.a", "t.b"], figures)
    assert check_cell("**3.99**", ["t.b"], figures)
    with pytest.raises(KeyError):
        check_cell("1.0", ["t.missing"], figures)


def test_every_figure_names_its_command_and_seed():
    figures = json.loads(FIGURES.read_text(encoding="utf-8"))
    for name, figure in figures.items():
        assert figure["commands"], name
        assert isinstance(figure["seed"], int), name
