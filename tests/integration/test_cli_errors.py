"""The command line's error policy, one bad input per row of a table.

Every bad input must give exit status 2, one line on stderr that names the file and the
row, column or key, no traceback, and no output (neither the ``--out`` target nor a
``.partial`` sibling). A bug gives exit status 1 and a log file holding the traceback.
The messages are listed in ``docs/errors.md``.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from helpers import REPO, run_cli, small_config_text

import study.cli
import study.cli._check
from study import load_robot

POSES = 30


@dataclass(frozen=True)
class Inputs:
    """Good inputs, made once per module."""

    folder: Path
    good: str  # measurement CSV text, 30 poses
    good_q: str  # the same with quaternion columns
    calibration: Path  # a folder written by 'study calibrate'
    config: str  # a small study config (TOML text)
    urdf: str  # the UR5 URDF text
    robot_toml: str  # robots/ur5.toml text


@pytest.fixture(scope="module")
def inputs(tmp_path_factory) -> Inputs:
    folder = tmp_path_factory.mktemp("good")
    simulate = ["simulate", "--robot", "ur5", "--truth", "factory-like:seed=1"]
    simulate += ["--poses", str(POSES), "--noise-mm", "0.02", "--seed", "1"]
    for args in (
        [*simulate, "--out", "good.csv"],
        [*simulate, "--orientation-noise-deg", "0.01", "--out", "good_q.csv"],
        ["calibrate", "--measurements", "good.csv", "--out", "cal", "--method", "lm", "--quiet"],
    ):
        done = run_cli(args, folder)
        assert done.returncode == 0, done.stderr
    return Inputs(
        folder=folder,
        good=(folder / "good.csv").read_text(encoding="utf-8"),
        good_q=(folder / "good_q.csv").read_text(encoding="utf-8"),
        calibration=folder / "cal",
        config=small_config_text(),
        urdf=load_robot("ur5").spec.urdf_path.read_text(encoding="utf-8"),
        robot_toml=(REPO / "robots" / "ur5.toml").read_text(encoding="utf-8"),
    )


# --- making bad inputs --------------------------------------------------------------
def rows(text: str) -> list[list[str]]:
    return [line.split(",") for line in text.splitlines()]


def joined(table: list[list[str]], newline: str = "\n") -> str:
    return newline.join(",".join(r) for r in table) + newline


def set_cell(text: str, line: int, column: str, value: str) -> str:
    """Line numbers as an editor shows them (header = line 1)."""
    table = rows(text)
    table[line - 1][table[0].index(column)] = value
    return joined(table)


def millimetres(text: str) -> str:
    table = rows(text)
    for row in table[1:]:
        for i in (6, 7, 8):
            row[i] = repr(float(row[i]) * 1000)
    return joined(table)


def semicolons_decimal_commas(text: str) -> str:
    """The file as a spreadsheet in a decimal-comma locale exports it."""
    return "\n".join(line.replace(",", ";").replace(".", ",") for line in text.splitlines()) + "\n"


def with_columns(text: str, names: list[str], value: str, line: int, bad: str) -> str:
    """``text`` with columns ``names`` holding ``value``, ``bad`` in each at ``line``."""
    table = rows(text)
    table[0] += names
    for number, row in enumerate(table[1:], start=2):
        row += [bad if number == line else value] * len(names)
    return joined(table)


def one_configuration(text: str) -> str:
    table = rows(text)
    return joined([table[0]] + [table[1]] * POSES)


def non_unit_quaternion(text: str) -> str:
    table = rows(text)
    table[2][9:13] = ["0.9", "0.0", "0.0", "0.0"]
    return joined(table)


def on_one_line(i: Inputs) -> str:
    """The measured points moved onto one line (the joint angles as they were)."""
    table = rows(i.good)
    for k, row in enumerate(table[1:]):
        row[6:9] = [repr(0.3 + 0.01 * k), repr(0.1 + 0.005 * k), "0.2"]
    return joined(table)


def wrist_only(i: Inputs, joint5_step: float = 0.0) -> str:
    """One posture with only the last joint turning: the tool point stays put (noise apart).

    With ``joint5_step`` (rad) joint 5 turns by that much from row to row: the tool
    points then lie on a short arc, nearly one line.
    """
    table = rows(i.good)
    out = [table[0]]
    for k in range(POSES):
        row = list(table[1])
        row[4] = repr(float(row[4]) + joint5_step * k)
        row[5] = repr(-3.0 + 0.2 * k)
        row[6:9] = [
            repr(float(v) + 1e-5 * ((k * c) % 3 - 1))
            for c, v in zip((1, 2, 5), row[6:9], strict=True)
        ]
        out.append(row)
    return joined(out)


def without_frame(i: Inputs) -> str:
    """The module's calibration's parameters.json without its frame."""
    data = json.loads((i.calibration / "parameters.json").read_text(encoding="utf-8"))
    del data["base_in_measurement_start"]
    return json.dumps(data)


BILLION_LAUGHS = """<?xml version="1.0"?>
<!DOCTYPE lolz [
  <!ENTITY lol "lol">
  <!ENTITY lol2 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">
  <!ENTITY lol3 "&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;">
]>
<robot name="lolz"><link name="&lol3;"/></robot>
"""


def first_mesh_is(urdf: str, filename: str) -> str:
    new, count = re.subn(r'<mesh filename="[^"]*"', f'<mesh filename="{filename}"', urdf, count=1)
    assert count == 1
    return new


def robot_toml(base: str, **keys: str) -> str:
    for key, value in keys.items():
        base, count = re.subn(rf'(?m)^{key} = ".*"$', f'{key} = "{value}"', base)
        assert count == 1, key
    return base


# --- the table ----------------------------------------------------------------------
@dataclass(frozen=True)
class Case:
    """A command line built from files written into the test's folder.

    ``files(inputs)`` gives {relative path: text or bytes}; ``args`` may use ``{cal}`` for
    the calibration folder, and text files ``{here}`` for the test's folder. ``expect``
    are substrings of the one stderr line (regexes when ``regex``); ``status`` 0 cases run
    ``check(folder)`` afterwards. ``out`` is the output path (None: the command writes none).
    """

    args: list[str]
    files: Callable[[Inputs], dict[str, str | bytes]] = lambda i: {}
    expect: tuple[str, ...] = ()
    status: int = 2
    out: str | None = "OUT"
    regex: bool = False
    check: Callable[[Path], None] | None = None


CALIBRATE = ["calibrate", "--robot", "ur5", "--measurements", "BAD.csv", "--out", "OUT"]
CALIBRATE += ["--method", "lm", "--quiet"]
REGISTER = ["register", "--calibration", "{cal}", "--measurements", "BAD.csv", "--out", "OUT"]
RUN = ["run", "study.toml", "--out", "OUT", "--quiet"]
CHECK = ["check", "--robot", "robot/bad.toml", "--poses", "5"]
PLAN_AFTER = ["plan", "--poses", "6", "--candidates", "50", "--out", "OUT/p.csv", "--after"]


def bad_csv(make: Callable[[Inputs], str | bytes]):
    return lambda i: {"BAD.csv": make(i)}


def bad_config(make: Callable[[str], str]):
    return lambda i: {"study.toml": make(i.config)}


def bad_robot(urdf_text: Callable[[Inputs], str] | None = None, **keys: str):
    """robot/bad.toml: robots/ur5.toml with ``keys`` replaced, and robot/some.urdf."""

    def files(i: Inputs) -> dict[str, str]:
        out = {"robot/bad.toml": robot_toml(i.robot_toml, **keys)}
        if urdf_text is not None:
            out["robot/some.urdf"] = urdf_text(i)
        return out

    return files


CALIBRATE_SERIAL = ["calibrate", "--robot", "robot/bad.toml", "--measurements", "BAD.csv"]
CALIBRATE_SERIAL += ["--out", "OUT", "--quiet"]


def bad_chain(old: str, new: str):
    """robot/bad.toml: robots/tiago.toml with ``old`` replaced by ``new`` (once), and a CSV."""

    def files(i: Inputs) -> dict[str, str]:
        text = (REPO / "robots" / "tiago.toml").read_text(encoding="utf-8")
        assert text.count(old) == 1, old
        return {"robot/bad.toml": text.replace(old, new), "BAD.csv": i.good}

    return files


def wam_rows() -> str:
    """A measurement CSV of the nominal WAM (7 joints), 30 rows."""
    wam = load_robot("wam")
    q = wam.sample_configurations(POSES, np.random.default_rng(0))
    lines = [",".join([f"q{j}" for j in range(1, 8)] + ["x", "y", "z"])]
    lines += [",".join(f"{v:.12g}" for v in row) for row in np.hstack([q, wam.tool_position(q)])]
    return "\n".join(lines) + "\n"


def bad_table(old: str, new: str):
    """robot/bad.toml: robots/wam.toml with ``old`` replaced by ``new`` (once), and a CSV."""

    def files(i: Inputs) -> dict[str, str]:
        text = (REPO / "robots" / "wam.toml").read_text(encoding="utf-8")
        assert text.count(old) == 1, old
        return {"robot/bad.toml": text.replace(old, new), "BAD.csv": wam_rows()}

    return files


def check_duplicates(folder: Path) -> None:
    report = json.loads((folder / "OUT" / "report.json").read_text(encoding="utf-8"))
    assert report["measurements"]["duplicate_rows"] == [[2, POSES + 2]]


def check_calibrated(folder: Path) -> None:
    assert (folder / "OUT" / "report.json").is_file()
    assert not (folder / "OUT" / "mine.txt").exists()


CASES = {
    # measurement files
    "csv-empty": Case(CALIBRATE, bad_csv(lambda i: ""), ("BAD.csv: line 1: the file is empty",)),
    "csv-no-header": Case(
        CALIBRATE,
        bad_csv(lambda i: i.good.split("\n", 1)[1]),
        ("BAD.csv: line 1: found numbers", "where the header row should be"),
    ),
    "csv-missing-column": Case(
        CALIBRATE,
        bad_csv(lambda i: joined([r[:-1] for r in rows(i.good)])),
        ("BAD.csv: line 1: missing column 'z'",),
    ),
    "csv-duplicate-column": Case(
        CALIBRATE,
        bad_csv(
            lambda i: joined(
                [r + (["x"] if n == 0 else ["0.1"]) for n, r in enumerate(rows(i.good))]
            )
        ),
        ("BAD.csv: line 1: column 'x' appears twice",),
    ),
    "csv-non-numeric": Case(
        CALIBRATE,
        bad_csv(lambda i: set_cell(i.good, 4, "q3", "abc")),
        ("BAD.csv: line 4, column 'q3': found 'abc'",),
    ),
    "csv-nan": Case(
        CALIBRATE,
        bad_csv(lambda i: set_cell(i.good, 2, "q3", "nan")),
        ("BAD.csv: line 2, column 'q3': found 'nan'", "finite"),
    ),
    "csv-inf": Case(
        CALIBRATE,
        bad_csv(lambda i: set_cell(i.good, 5, "x", "-inf")),
        ("BAD.csv: line 5, column 'x': found '-inf'", "finite"),
    ),
    "csv-wrong-field-count": Case(
        CALIBRATE,
        bad_csv(lambda i: joined([r[:-1] if n == 3 else r for n, r in enumerate(rows(i.good))])),
        ("BAD.csv: line 4: found 8 fields; expected 9",),
    ),
    "csv-millimetres": Case(
        CALIBRATE,
        bad_csv(lambda i: millimetres(i.good)),
        ("BAD.csv: line 2:", "looks like millimetres?"),
    ),
    "csv-joint-limit": Case(
        CALIBRATE,
        bad_csv(lambda i: set_cell(i.good, 3, "q3", "4.0")),
        ("BAD.csv: line 3, column 'q3': found 4", "limits"),
    ),
    "csv-non-unit-quaternion": Case(
        CALIBRATE,
        bad_csv(lambda i: non_unit_quaternion(i.good_q)),
        ("BAD.csv: line 3, columns qw, qx, qy, qz", "norm 0.9"),
    ),
    "csv-too-few-rows": Case(
        CALIBRATE,
        bad_csv(lambda i: joined(rows(i.good)[:4])),
        (r"BAD\.csv.*: 3 training rows; .* need at least \d+ rows",),
        regex=True,
    ),
    "csv-one-configuration": Case(  # fails inside the output folder: its parents go too
        [*CALIBRATE[:5], "--out", "new/deeper/OUT", *CALIBRATE[7:]],
        bad_csv(lambda i: one_configuration(i.good)),
        (r"BAD\.csv.*rank-deficient.*cannot see d_\w+\[\d\]",),
        out="new/deeper/OUT",
        regex=True,
    ),
    "csv-decimal-commas-without-mapping": Case(
        CALIBRATE,
        bad_csv(lambda i: semicolons_decimal_commas(i.good)),
        (
            "BAD.csv: line 1: missing column 'q1'",
            "looks ';'-separated with decimal commas (e.g. '",
            "declare delimiter = ';' and decimal = ','",
        ),
    ),
    "csv-decimal-comma-not-declared": Case(
        [*CALIBRATE, "--mapping", "delimiter=;"],
        bad_csv(lambda i: semicolons_decimal_commas(i.good)),
        (
            "BAD.csv: line 2, column 'q1': found '",
            "looks like a decimal comma? declare decimal = ','",
        ),
    ),
    "csv-degrees-beyond-limits": Case(
        [*CALIBRATE, "--mapping", "angle_unit=deg"],
        bad_csv(lambda i: set_cell(i.good, 3, "q3", "400")),
        (
            "BAD.csv: line 3, column 'q3': found 400 deg; expected within the URDF limits [-180, 180] deg",
        ),
    ),
    "csv-summed-column-bad-cell": Case(
        [*CALIBRATE, "--mapping", "x=x+dx"],
        bad_csv(lambda i: with_columns(i.good, ["dx"], "0.0", 4, "abc")),
        ("BAD.csv: line 4, column 'dx' (x): found 'abc'; expected a decimal number in m",),
    ),
    "csv-std-not-positive": Case(
        CALIBRATE,
        bad_csv(lambda i: with_columns(i.good, ["sx", "sy", "sz"], "1e-5", 3, "0")),
        ("BAD.csv: line 3, column 'sx': found 0 m", "expected a standard deviation > 0 m"),
    ),
    "mapping-bad-angle-unit": Case(
        [*CALIBRATE, "--mapping", "angle_unit=degree"],
        bad_csv(lambda i: i.good),
        (
            "mapping 'angle_unit=degree': key 'angle_unit': found 'degree'",
            "expected one of 'rad', 'deg'",
        ),
    ),
    "csv-bom-crlf-accepted": Case(
        CALIBRATE,
        bad_csv(lambda i: b"\xef\xbb\xbf" + joined(rows(i.good), "\r\n").encode()),
        status=0,
        check=check_calibrated,
    ),
    "csv-duplicate-row-accepted": Case(
        CALIBRATE,
        bad_csv(lambda i: i.good + i.good.splitlines()[1] + "\n"),
        status=0,
        check=check_duplicates,
    ),
    # configs
    "config-unknown-key": Case(
        RUN,
        bad_config(lambda c: c.replace("noise_mm =", "nosie_mm =")),
        ("study.toml [device]: unknown key 'nosie_mm'; did you mean 'noise_mm'?",),
    ),
    "config-wrong-type": Case(
        RUN,
        bad_config(lambda c: c.replace("trials = 5", 'trials = "five"')),
        ("study.toml [experiment]: key 'trials': expected int, found str 'five'",),
    ),
    "config-negative-sigma": Case(
        RUN,
        bad_config(lambda c: c.replace("prior_length_mm = 1.0", "prior_length_mm = -1")),
        ("study.toml [calibration]: key 'prior_length_mm': expected a value > 0, found -1",),
    ),
    "config-population-1": Case(
        RUN,
        bad_config(lambda c: c.replace("population = 200", "population = 1")),
        ("study.toml [ga]: key 'population': expected at least 2, found 1",),
    ),
    "config-generations-0": Case(
        RUN,
        bad_config(lambda c: c.replace("generations = 40", "generations = 0")),
        ("study.toml [ga]: key 'generations': expected a value > 0, found 0",),
    ),
    "config-missing-file": Case(
        ["run", "nope.toml", "--out", "OUT", "--quiet"],
        expect=("nope.toml: config file not found",),
    ),
    "config-malformed-toml": Case(
        RUN,
        bad_config(lambda c: c.replace("[device]", "[device")),
        ("study.toml: not valid TOML", "line "),
    ),
    "config-unknown-robot": Case(
        RUN,
        bad_config(lambda c: c.replace('robot = "ur5"', 'robot = "ur55"')),
        ("study.toml: key 'robot':", "'ur55' not found", "available robots are", "ur5"),
    ),
    "config-target-outside-workspace": Case(
        RUN,
        bad_config(
            lambda c: re.sub(r"(?m)^targets_mm = .*$", "targets_mm = {A = [3000.0, 0.0, 100.0]}", c)
        ),
        ("study.toml [experiment]: key 'targets_mm.A'", "(3000.0, 0.0, 100.0) mm: unreachable"),
    ),
    # robot descriptions
    "robot-urdf-missing": Case(
        CHECK, bad_robot(urdf="missing.urdf"), ("missing.urdf: URDF file not found",), out=None
    ),
    "robot-urdf-not-xml": Case(
        CHECK,
        bad_robot(lambda i: "this is not <xml", urdf="some.urdf"),
        ("some.urdf: malformed XML",),
        out=None,
    ),
    "robot-urdf-xml-entities": Case(
        CHECK,
        bad_robot(lambda i: BILLION_LAUGHS, urdf="some.urdf"),
        ("some.urdf: refused: the URDF uses XML entities or DTDs",),
        out=None,
    ),
    "robot-mesh-etc-passwd": Case(
        CHECK,
        bad_robot(lambda i: first_mesh_is(i.urdf, "/etc/passwd"), urdf="some.urdf"),
        ("some.urdf: mesh '/etc/passwd' refused",),
        out=None,
    ),
    "robot-mesh-outside-package": Case(
        CHECK,
        bad_robot(lambda i: first_mesh_is(i.urdf, "../../x.stl"), urdf="some.urdf"),
        ("some.urdf: mesh '../../x.stl' refused: it points outside",),
        out=None,
    ),
    "robot-mesh-package-root": Case(
        CHECK,
        lambda i: {
            "evil.stl": "solid evil\nendsolid evil\n",
            **bad_robot(
                lambda i: first_mesh_is(i.urdf, "package://{here}/evil.stl"), urdf="some.urdf"
            )(i),
        },
        ("some.urdf: mesh 'package:///", "evil.stl' refused"),
        out=None,
    ),
    "robot-unknown-tool-frame": Case(
        CHECK,
        bad_robot(tool_frame="tool9"),
        ("bad.toml: key 'tool_frame': frame 'tool9' is not in", "frames are", "tool0"),
        out=None,
    ),
    "robot-dh-not-derived": Case(
        CHECK,
        lambda i: {"robot/bad.toml": i.robot_toml.replace("0.10915, 0.09465", "0.2, 0.09465")},
        (
            "bad.toml: the [dh] table does not reproduce ur5_robot.urdf: d_m[3] is 0.2, "
            "derived from the URDF 0.10915 (tolerance 1e-07)",
        ),
        out=None,
    ),
    # serial arms (robots/tiago.toml, a [chain] table)
    "chain-unknown-joint": Case(
        CALIBRATE_SERIAL,
        bad_chain('"arm_7_joint",', '"arm_9_joint",'),
        ("bad.toml: joint 'arm_9_joint' is not in tiago_no_hand.urdf; joints are",),
    ),
    "chain-not-serial": Case(
        CALIBRATE_SERIAL,
        bad_chain('"arm_1_joint",\n    "arm_2_joint",', '"arm_2_joint",\n    "arm_1_joint",'),
        (
            "bad.toml [chain]: joints torso_lift_joint, arm_2_joint, arm_1_joint",
            "not a serial chain",
        ),
    ),
    "chain-unknown-key": Case(
        CALIBRATE_SERIAL,
        bad_chain("limit_margin = ", "limit_margn = "),
        ("bad.toml [chain]: unknown key 'limit_margn'; did you mean 'limit_margin'?",),
    ),
    "chain-tool-not-last": Case(
        CALIBRATE_SERIAL,
        bad_chain('tool_frame = "wrist_ft_tool_link"', 'tool_frame = "arm_3_link"'),
        ("bad.toml: tool frame 'arm_3_link' is not on the last joint",),
    ),
    # robots from a D-H table (robots/wam.toml, a [dh_table])
    "robot-mapping-joints": Case(
        ["calibrate", "--robot", "wam", "--measurements", "BAD.csv", "--mapping", "jacobi_ur5"]
        + ["--measurement-frame", "unknown", "--out", "OUT", "--quiet"],
        bad_csv(
            lambda i: (
                "step_order,x_t,y_t,z_t,x_dif,y_dif,z_dif,"
                + ",".join(f"joint_{j}" for j in range(1, 7))
                + "\n0,500,0,100,0.1,0.1,0.1,0,10,0,20,0,10\n"
            )
        ),
        (
            "BAD.csv: line 1: missing column 'q7' (the robot wam has 7 joints, the mapping ",
            "jacobi_ur5.toml names 6)",
        ),
    ),
    "table-unknown-key": Case(
        CALIBRATE_SERIAL,
        bad_table('convention = "standard"', 'convention = "standard"\nd_mm = [0.0]'),
        ("bad.toml [dh_table]: unknown key 'd_mm'; did you mean 'd_m'?",),
    ),
    "table-bad-convention": Case(
        CALIBRATE_SERIAL,
        bad_table('convention = "standard"', 'convention = "craig"'),
        (
            "bad.toml [dh_table]: key 'convention': expected one of standard, modified, "
            "found 'craig'",
        ),
    ),
    "table-short-column": Case(
        CALIBRATE_SERIAL,
        bad_table("a_m = [0.0, 0.0, 0.045, -0.045, 0.0, 0.0, 0.0]", "a_m = [0.0, 0.045]"),
        ("bad.toml [dh_table]: key 'a_m' must be a list of 7 finite numbers, found [0.0, 0.045]",),
    ),
    "table-no-limits": Case(
        CALIBRATE_SERIAL,
        bad_table("[limits]", "[limit]"),
        ("bad.toml: unknown key 'limit'; did you mean 'limits'?",),
    ),
    "table-check": Case(
        ["check", "--robot", "wam"],
        expect=("wam.toml: robot 'wam' has no typed D-H table (built from its [dh_table]",),
        out=None,
    ),
    "table-compliance": Case(
        [*CALIBRATE_SERIAL, "--compliance"],
        bad_table("[limits]", "[limits]"),
        (
            "--compliance: ",
            "bad.toml: the links carry no inertias (total mass 0 kg)",
        ),
    ),
    # the cell of a robot file ([workcell]: robots/ur5.toml's, or added to robots/wam.toml)
    "workcell-unknown-key": Case(
        CHECK,
        lambda i: {"robot/bad.toml": i.robot_toml.replace("clearance_m =", "clearence_m =")},
        ("bad.toml [workcell]: unknown key 'clearence_m'; did you mean 'clearance_m'?",),
        out=None,
    ),
    "workcell-needs-plane": Case(
        CHECK,
        lambda i: {"robot/bad.toml": i.robot_toml.replace("plane_height_m = 0.0\n", "")},
        ("bad.toml [workcell]: key 'clearance_m' needs 'plane_height_m'",),
        out=None,
    ),
    "workcell-target-not-a-point": Case(
        CHECK,
        lambda i: {
            "robot/bad.toml": i.robot_toml.replace("B = [432.3, 256.7, 132.5]", "B = [1.0, 2.0]")
        },
        ("bad.toml [workcell]: key 'targets_mm': target 'B': expected 3 numbers x, y, z (mm)",),
        out=None,
    ),
    "workcell-approach": Case(
        CHECK,
        lambda i: {"robot/bad.toml": i.robot_toml.replace('approach = "down"', 'approach = "up"')},
        ("bad.toml [workcell]: key 'approach': expected one of any, down, found 'up'",),
        out=None,
    ),
    "workcell-plane-without-meshes": Case(
        ["simulate", "--robot", "robot/bad.toml", "--poses", "5", "--out", "OUT/m.csv"],
        bad_table("[limits]", "[workcell]\nplane_height_m = 0.0\n\n[limits]"),
        (
            "bad.toml: robot 'wam' has no collision model (built from its D-H table): "
            "the mounting plane cannot be tested",
        ),
    ),
    "drift-no-column": Case(
        [*CALIBRATE, "--drift", "temperature"],
        bad_csv(lambda i: i.good),
        (
            "BAD.csv: the model drifts with temperature_c (--drift temperature) but the file "
            "has no temperature_c column",
        ),
    ),
    # outputs
    "out-exists": Case(
        [*CALIBRATE[:4], "good.csv", *CALIBRATE[5:]],
        lambda i: {"good.csv": i.good, "OUT/mine.txt": "keep me"},
        ("OUT: exists already; pass --force",),
    ),
    "out-exists-force": Case(
        [*CALIBRATE[:4], "good.csv", *CALIBRATE[5:], "--force"],
        lambda i: {"good.csv": i.good, "OUT/mine.txt": "keep me"},
        status=0,
        check=check_calibrated,
    ),
    "out-inside-a-file": Case(
        [*CALIBRATE[:4], "good.csv", "--out", "good.csv/OUT", *CALIBRATE[7:]],
        lambda i: {"good.csv": i.good},
        ("good.csv/OUT: good.csv is not a folder",),
        out=None,
    ),
    "out-cannot-make-folder": pytest.param(
        Case(
            ["simulate", "--poses", "5", "--out", "/proc/study-test/x.csv"],
            expect=("/proc/study-test/x.csv: cannot make its folder",),
            out=None,
        ),
        marks=pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs Linux /proc"),
    ),
    # usage
    "usage-missing-measurements": Case(
        ["calibrate", "--out", "OUT"],
        expect=("study calibrate: error: the following arguments are required: --measurements",),
    ),
    "usage-misspelt-option": Case(
        [*CALIBRATE, "--measurment-frame", "unknown"],
        bad_csv(lambda i: i.good),
        (
            "study calibrate: error: unrecognized arguments: --measurment-frame unknown; "
            "did you mean '--measurement-frame'? (see 'study calibrate --help')",
        ),
    ),
    "usage-misspelt-required-option": Case(
        ["calibrate", "--measurments", "m.csv", "--out", "OUT"],
        expect=(
            "study calibrate: error: unrecognized arguments: --measurments m.csv; "
            "did you mean '--measurements'? (see 'study calibrate --help')",
        ),
    ),
    "help-unknown-topic": Case(
        ["help", "measurments"],
        expect=("help topic 'measurments': not found; did you mean 'measurements'?",),
        out=None,
    ),
    "plan-nan": Case(
        ["simulate", "--poses-from", "plan.csv", "--out", "OUT/m.csv"],
        lambda i: {"plan.csv": "q1,q2,q3,q4,q5,q6\n0,-1.5,0,-1.5,0,0\n0,-1.5,nan,-1.5,0,0\n"},
        ("plan.csv line 3, column 'q3': found 'nan'; expected a finite joint angle (rad)",),
    ),
    # planning after a calibration's training postures (the module's: a UR5's, 30 rows)
    "plan-after-no-folder": Case(
        [*PLAN_AFTER, "nope"],
        expect=(
            "--after nope/training_postures.csv: not found; expected a folder written by "
            "'study calibrate' (nope is not a folder)",
        ),
        out="OUT/p.csv",
    ),
    "plan-after-no-postures": Case(
        [*PLAN_AFTER, "old"],
        lambda i: {"old/parameters.json": "{}"},
        ("--after old/training_postures.csv: not found; expected a folder written by",),
        out="OUT/p.csv",
    ),
    "plan-after-other-robot": Case(
        [*PLAN_AFTER, "{cal}", "--robot", "z1"],
        expect=("cal/parameters.json: a calibration of the ur5; expected one of the z1 (--robot)",),
        out="OUT/p.csv",
    ),
    "plan-after-other-joints": Case(
        [*PLAN_AFTER, "cal8"],
        lambda i: {"cal8/training_postures.csv": "q1,q2,q3,q4,q5,q6,q7,q8\n0,0,0,0,0,0,0,0\n"},
        (
            "--after cal8/training_postures.csv line 1: expected the header q1,q2,q3,q4,q5,q6 "
            "(the robot's 6 joints), found 'q1,q2,q3,q4,q5,q6,q7,q8' (a calibration of "
            "another robot?)",
        ),
        out="OUT/p.csv",
    ),
    # re-registration (the calibration: the module's, known frame, 30 rows)
    "register-too-few-rows": Case(
        REGISTER,
        bad_csv(lambda i: joined(rows(i.good)[:4])),
        ("BAD.csv: 3 rows to re-register; the frame (6 parameters) needs at least 4 rows",),
    ),
    "register-too-few-rows-marker": Case(
        [*REGISTER, "--tool-point", "unknown"],
        bad_csv(lambda i: joined(rows(i.good)[:6])),
        (
            "BAD.csv: 5 rows to re-register; the frame and the marker (9 parameters) need at least 6",
        ),
    ),
    "register-one-point": Case(
        REGISTER,
        bad_csv(lambda i: one_configuration(i.good)),
        ("BAD.csv: the 30 measured points are all one point; a frame needs at least 3 points not",),
    ),
    "register-collinear": Case(
        REGISTER,
        bad_csv(on_one_line),
        ("BAD.csv: the 30 measured points lie on one line (spread", "measure rows spread in space"),
    ),
    "register-wrist-only": Case(
        REGISTER,
        bad_csv(wrist_only),
        ("BAD.csv: the 30 rows do not fix the frame: the frame-only Jacobian has rank 3 of 6",),
    ),
    "register-nearly-one-line": Case(
        REGISTER,
        bad_csv(lambda i: wrist_only(i, 1e-3)),
        ("BAD.csv: the 30 rows hardly fix the frame: the frame-only Jacobian's condition number",),
    ),
    "register-no-calibration": Case(
        ["register", "--calibration", "nope", "--measurements", "BAD.csv", "--out", "OUT"],
        bad_csv(lambda i: i.good),
        ("nope/parameters.json: not found; expected a folder written by 'study calibrate'",),
    ),
    "register-no-frame": Case(
        ["register", "--calibration", "cal", "--measurements", "BAD.csv", "--out", "OUT"],
        lambda i: {"BAD.csv": i.good, "cal/parameters.json": without_frame(i)},
        ("cal/parameters.json: malformed (KeyError: 'base_in_measurement_start')",),
    ),
    "register-other-robot": Case(
        REGISTER,
        bad_csv(lambda i: "q1,q2,q3,q4,q5,q6,q7,x,y,z\n0,0,0,0,0,0,0,0.5,0,0.2\n"),
        ("BAD.csv: line 1, column 7: unknown column 'q7'", "(the calibration ", "is of the ur5"),
    ),
    # compensation
    "compensate-no-calibration": Case(
        ["compensate", "--calibration", "nope", "--target", "0.5,0,0.1"],
        expect=("nope/parameters.json: not found; expected a folder written by 'study calibrate'",),
        out=None,
    ),
    "compensate-unreachable": Case(
        ["compensate", "--calibration", "{cal}", "--target", "3,0,0"],
        expect=("target 3,0,0 m at (3000.0, 0.0, 0.0) mm: unreachable", "within 1.19 m"),
        out=None,
    ),
    "compensate-millimetres-as-metres": Case(
        ["compensate", "--calibration", "{cal}", "--target", "515.5,0,132.5"],
        expect=("--target 515.5,0,132.5 m is 532.256 m from the base", "add --units mm"),
        out=None,
    ),
    "compensate-metres-as-millimetres": Case(
        ["compensate", "--calibration", "{cal}", "--target", "0.4,0.2,0.5", "--units", "mm"],
        expect=(
            "--target 0.4,0.2,0.5 mm is 0.67082 mm from the base's origin, inside the arm's "
            "base (its reach is 1193 mm): metres? drop --units mm",
        ),
        out=None,
    ),
}


def snapshot(folder: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(folder)): p.read_bytes() if p.is_file() else b"<dir>"
        for p in sorted(folder.rglob("*"))
    }


@pytest.mark.parametrize("case", list(CASES.values()), ids=list(CASES))
def test_bad_input(case: Case, inputs: Inputs, tmp_path: Path):
    for name, content in case.files(inputs).items():
        path = tmp_path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            content = content.replace("{here}", str(tmp_path))
            path.write_text(content, encoding="utf-8", newline="")
    before = snapshot(tmp_path)
    args = [a.format(cal=inputs.calibration) for a in case.args]
    done = run_cli(args, tmp_path)
    message = done.stderr.strip()

    assert "Traceback" not in done.stdout + done.stderr
    assert done.returncode == case.status, done.stderr
    if case.out is not None:
        out = tmp_path / case.out
        assert not list(out.parent.glob(f".{out.name}.partial*")), "a temporary folder remains"
    if case.status == 0:
        assert case.check is not None
        case.check(tmp_path)
        return
    assert message and "\n" not in message, f"expected one line, found {done.stderr!r}"
    for expected in case.expect:
        if case.regex:
            assert re.search(expected, message), (expected, message)
        else:
            assert expected in message, (expected, message)
    # nothing written: the folder is exactly as before (an existing --out untouched)
    assert snapshot(tmp_path) == before
    if case.out is not None and case.out.split("/")[0] not in before:
        assert not (tmp_path / case.out).exists()


def test_bug_gives_status_1_and_a_log(monkeypatch, capsys, tmp_path):
    """A bug (not a StudyError) exits 1 and prints the path of a log holding the traceback."""

    def broken(args):
        raise RuntimeError("deliberate bug for the test")

    monkeypatch.setattr(study.cli._check, "run", broken)
    monkeypatch.setattr("tempfile.tempdir", str(tmp_path))
    status = study.cli.main(["check", "--poses", "5"])
    err = capsys.readouterr().err.strip()
    assert status == 1
    assert "\n" not in err and "RuntimeError: deliberate bug for the test" in err
    match = re.search(r"traceback in (\S+)$", err)
    assert match, err
    log = Path(match.group(1))
    assert log.is_file() and log.parent == tmp_path
    text = log.read_text(encoding="utf-8")
    assert "Traceback" in text and "deliberate bug for the test" in text
