"""Tests of study.measurements: format, column mappings, strict validation, round trips."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import pytest
from helpers import SHARED_DATA, needs_data
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from study import load_robot
from study.errors import MeasurementError, OutputError
from study.export import format_measurements, write_measurements
from study.measurements import (
    FIGAROH_UR10E_MAPPING,
    QUATERNION_NORM_TOL,
    Mapping,
    Measurements,
    read_mapping,
    read_measurements,
)
from study.resources import mappings_dir

POSITION_TOL_M = 1e-12
ANGLE_TOL_RAD = 1e-12
QUATERNION_TOL = 1e-12
FIGAROH_ROTATION_AGREEMENT_RAD = 0.01  # median gap of relative rotation angles, file vs FK
SEED = 20240611

FIGAROH_FILE = SHARED_DATA / "figaroh_ur10e_calibration.csv"
FIGAROH_ROWS = 23
needs_figaroh = needs_data(FIGAROH_FILE.name)

HEADER = "q1,q2,q3,q4,q5,q6,x,y,z"
ROW_A = "0.1,-1.0,1.0,0.0,1.5,0.0,0.5,0.1,0.3"
ROW_B = "0.2,-1.1,1.0,0.0,1.5,0.0,0.4,0.2,0.3"
GOOD = f"{HEADER}\n{ROW_A}\n{ROW_B}\n"


@pytest.fixture(scope="module")
def robot():
    return load_robot("ur5")


def random_measurements(rng: np.random.Generator, n: int, with_quaternions: bool) -> Measurements:
    """Plausible UR5 measurements with awkward floats mixed in (shapes (n, 6), (n, 3))."""
    q = rng.uniform(-3.0, 3.0, size=(n, 6))
    q[0, 0] = -0.0
    q[1, 1] = 1e-300
    q[2, 2] = 0.1
    positions = rng.uniform(-0.6, 0.6, size=(n, 3))
    positions[0, 0] = 1 / 3
    quats = None
    if with_quaternions:
        quats = Rotation.random(n, random_state=SEED).as_quat()[:, [3, 0, 1, 2]]
    return Measurements.from_arrays(q, positions, quats, source="<random>")


def write(tmp_path: Path, text: str | bytes, name: str = "poses.csv") -> Path:
    path = tmp_path / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_bytes(text.encode("utf-8"))
    return path


# --- round trips ------------------------------------------------------------------------
@pytest.mark.parametrize("with_quaternions", [False, True])
def test_round_trip_gives_identical_arrays(tmp_path, robot, with_quaternions):
    rng = np.random.default_rng(SEED)
    original = random_measurements(rng, 40, with_quaternions)
    path = tmp_path / "out.csv"
    write_measurements(path, original)
    back = read_measurements(path, robot=robot)
    np.testing.assert_array_equal(back.q, original.q)
    np.testing.assert_array_equal(back.positions_m, original.positions_m)
    if with_quaternions:
        np.testing.assert_array_equal(back.quaternions, original.quaternions)
    else:
        assert back.quaternions is None
    np.testing.assert_array_equal(back.rows, np.arange(2, 42))
    assert np.signbit(back.q[0, 0])  # -0.0 survives
    assert back.source == str(path)


def test_writing_twice_gives_identical_bytes(tmp_path):
    rng = np.random.default_rng(SEED)
    data = random_measurements(rng, 25, True)
    first, second = tmp_path / "a.csv", tmp_path / "b.csv"
    write_measurements(first, data)
    write_measurements(second, data)
    bytes_a = first.read_bytes()
    write_measurements(first, data)  # replacing a file gives the same bytes again
    assert bytes_a == second.read_bytes() == first.read_bytes()
    assert b"\r" not in bytes_a and bytes_a.endswith(b"\n")
    assert bytes_a.decode() == format_measurements(data)
    rewritten = tmp_path / "c.csv"
    write_measurements(rewritten, read_measurements(first))
    assert rewritten.read_bytes() == bytes_a


def test_write_error_is_an_output_error(tmp_path):
    with pytest.raises(OutputError, match="cannot write"):
        write_measurements(tmp_path, Measurements.from_arrays(np.zeros((1, 6)), np.zeros((1, 3))))


# --- accepted variations ---------------------------------------------------------------------
def test_bom_and_crlf_are_accepted(tmp_path):
    plain = read_measurements(write(tmp_path, GOOD, "plain.csv"))
    crlf = GOOD.replace("\n", "\r\n").encode("utf-8")
    variant = read_measurements(write(tmp_path, b"\xef\xbb\xbf" + crlf, "bom.csv"))
    np.testing.assert_array_equal(variant.q, plain.q)
    np.testing.assert_array_equal(variant.positions_m, plain.positions_m)
    np.testing.assert_array_equal(variant.rows, [2, 3])


def test_blank_lines_are_skipped_and_counted(tmp_path):
    m = read_measurements(write(tmp_path, f"\n{HEADER}\n\n{ROW_A}\n  \n{ROW_B}\n\n"))
    np.testing.assert_array_equal(m.rows, [4, 6])


def test_quoted_fields_and_spaces_are_read(tmp_path):
    text = '"q1", q2 ,q3,q4,q5,q6,x,y,z\n' + ' 0.1 ,"-1.0",1,0,1.5,0,0.5,0.1,0.3\n'
    m = read_measurements(write(tmp_path, text))
    np.testing.assert_allclose(m.q[0, :2], [0.1, -1.0], atol=ANGLE_TOL_RAD)


def test_duplicate_rows_are_reported_not_dropped(tmp_path):
    text = f"{HEADER}\n{ROW_A}\n{ROW_B}\n{ROW_A}\n{ROW_A}\n"
    m = read_measurements(write(tmp_path, text))
    assert len(m) == 4
    assert m.duplicates == ((2, 4), (2, 5))


def test_urdf_joint_names_need_no_mapping_when_the_robot_is_given(tmp_path, robot):
    header = ",".join(robot.joint_names) + ",x,y,z"
    path = write(tmp_path, f"{header}\n{ROW_A}\n")
    m = read_measurements(path, robot=robot)
    np.testing.assert_array_equal(m.q[0], [0.1, -1.0, 1.0, 0.0, 1.5, 0.0])
    with pytest.raises(MeasurementError, match="missing column 'q1'"):
        read_measurements(path)


def test_quaternion_columns_are_read_as_given(tmp_path):
    text = f"{HEADER},qw,qx,qy,qz\n{ROW_A},1,0,0,0\n{ROW_B},0.9999,0.0,0.0,0.0\n"
    m = read_measurements(write(tmp_path, text))
    np.testing.assert_array_equal(m.quaternions, [[1, 0, 0, 0], [0.9999, 0, 0, 0]])


def test_ignored_columns(tmp_path):
    path = write(tmp_path, f"{HEADER},temp,note\n{ROW_A},21.5,ok\n")
    assert len(read_measurements(path, mapping="ignore=temp,ignore=note")) == 1
    assert len(read_measurements(path, mapping={"ignore": ["*"]})) == 1
    with pytest.raises(MeasurementError, match="unknown column 'note'"):
        read_measurements(path, mapping="ignore=temp")


# --- units and frames ------------------------------------------------------------------------
MM_TEXT = f"{HEADER}\n0.1,-1.0,1.0,0.0,1.5,0.0,500,100,300\n0.2,-1.1,1.0,0.0,1.5,0.0,400,200,300\n"


@pytest.mark.parametrize("frame", ["base", "device"])
def test_a_millimetre_file_is_detected(tmp_path, robot, frame):
    path = write(tmp_path, MM_TEXT)
    with pytest.raises(MeasurementError, match=r"looks like millimetres\?") as caught:
        read_measurements(path, robot=robot, frame=frame)
    assert str(path) in str(caught.value) and "line 2" in str(caught.value)
    m = read_measurements(path, robot=robot, frame=frame, mapping="unit=mm")
    np.testing.assert_allclose(m.positions_m[0], [0.5, 0.1, 0.3], atol=POSITION_TOL_M)


def test_a_metre_file_declared_as_millimetres_is_detected(tmp_path, robot):
    path = write(tmp_path, GOOD)
    with pytest.raises(MeasurementError, match=r"looks like metres\?"):
        read_measurements(path, robot=robot, mapping="unit=mm")


def test_a_far_tracker_is_fine_in_a_device_frame(tmp_path, robot):
    text = f"{HEADER}\n0.1,-1.0,1.0,0.0,1.5,0.0,3.5,0.1,0.3\n0.2,-1.1,1.0,0.0,1.5,0.0,3.1,0.4,0.2\n"
    path = write(tmp_path, text)
    m = read_measurements(path, robot=robot, frame="device")
    np.testing.assert_allclose(m.positions_m[:, 0], [3.5, 3.1], atol=POSITION_TOL_M)
    with pytest.raises(MeasurementError, match="frame='device'"):
        read_measurements(path, robot=robot, frame="base")


def test_rpy_convention_is_rz_ry_rx(tmp_path):
    roll, pitch, yaw = 0.3, -0.7, 2.1
    path = write(tmp_path, f"{HEADER},r,p,w\n{ROW_A},{roll},{pitch},{yaw}\n")
    m = read_measurements(path, mapping="roll=r,pitch=p,yaw=w,rpy_convention=xyz-extrinsic")

    def axis(k, a):
        c, s = np.cos(a), np.sin(a)
        i, j = [(1, 2), (2, 0), (0, 1)][k]
        R = np.eye(3)
        R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
        return R

    expected = axis(2, yaw) @ axis(1, pitch) @ axis(0, roll)
    w, x, y, z = m.quaternions[0]
    got = Rotation.from_quat([x, y, z, w]).as_matrix()
    np.testing.assert_allclose(got, expected, atol=QUATERNION_TOL)
    assert w >= 0.0


# --- the table of bad inputs -----------------------------------------------------------------
BAD_INPUTS = [
    # id, file content, read_measurements options, tokens the message must hold
    ("empty file", "", {}, ["line 1", "empty"]),
    ("only blank lines", "\n  \r\n", {}, ["line 1", "empty"]),
    ("missing header", f"{ROW_A}\n{ROW_B}\n", {}, ["line 1", "header"]),
    ("missing column", "q1,q2,q3,q4,q5,q6,x,y\n0,0,0,0,0,0,1,1\n", {}, ["line 1", "'z'"]),
    ("duplicate column", f"{HEADER},x\n{ROW_A},1\n", {}, ["line 1", "'x'", "twice"]),
    ("unknown column", f"{HEADER},temp\n{ROW_A},1\n", {}, ["line 1", "column 10", "'temp'"]),
    ("empty column name", f"{HEADER},\n{ROW_A},\n", {}, ["line 1", "column 10"]),
    ("non-numeric cell", f"{GOOD}0.1,-1,abc,0,0,0,0.5,0.1,0.3\n", {}, ["line 4", "'q3'", "abc"]),
    ("empty cell", f"{HEADER}\n0.1,-1,,0,0,0,0.5,0.1,0.3\n", {}, ["line 2", "'q3'", "empty"]),
    ("python-only number", f"{HEADER}\n0.1,-1,1_0,0,0,0,0.5,0.1,0.3\n", {}, ["line 2", "'q3'"]),
    ("non-ASCII digit", f"{HEADER}\n0.1,-1,\u0661,0,0,0,0.5,0.1,0.3\n", {}, ["line 2", "'q3'"]),
    ("NaN", f"{HEADER}\n0.1,-1,nan,0,0,0,0.5,0.1,0.3\n", {}, ["line 2", "'q3'", "finite"]),
    ("inf", f"{HEADER}\n0.1,-1,0,0,0,0,-inf,0.1,0.3\n", {}, ["line 2", "'x'", "finite"]),
    ("overflow", f"{HEADER}\n0.1,-1,0,0,0,0,1e999,0.1,0.3\n", {}, ["line 2", "'x'", "finite"]),
    ("too few fields", f"{GOOD}0.1,-1,0,0,0,0,0.5,0.1\n", {}, ["line 4", "8 fields", "9"]),
    ("too many fields", f"{GOOD}0.1,-1,0,0,0,0,0.5,0.1,0.3,7\n", {}, ["line 4", "10 fields"]),
    ("unclosed quote", f'{HEADER}\n0.1,"-1,0,0,0,0,0.5,0.1,0.3\n', {}, ["line 2", "quote"]),
    ("semicolons", GOOD.replace(",", ";"), {}, ["line 1", "';'-separated"]),
    ("old Mac endings", GOOD.replace("\n", "\r"), {}, ["line 1", "carriage return"]),
    ("not UTF-8", f"{GOOD}0.1,".encode() + b"\xff\n", {}, ["line 4", "UTF-8"]),
    ("millimetres", MM_TEXT, {"robot": True}, ["line 2", "looks like millimetres?"]),
    (
        "unreachable point",
        f"{HEADER}\n{ROW_A}\n0.2,-1.1,1.0,0.0,1.5,0.0,0.4,0.2,2.0\n",
        {"robot": True},
        ["line 3", "from the base origin"],
    ),
    (
        "spread too wide for the robot",
        f"{GOOD}0.2,-1.1,1.0,0.0,1.5,0.0,0.4,0.2,9.0\n",
        {"robot": True, "frame": "device"},
        ["line 4", "centroid"],
    ),
    (
        "joint outside the URDF limits",
        f"{HEADER}\n{ROW_A}\n0.2,-1.1,4.0,0.0,1.5,0.0,0.4,0.2,0.3\n",
        {"robot": True},
        ["line 3", "'q3'", "limits", "elbow_joint"],
    ),
    (
        "joint angles in degrees",
        f"{HEADER}\n0.2,-1.1,90,0.0,1.5,0.0,0.4,0.2,0.3\n",
        {"robot": True},
        ["line 2", "'q3'", "degrees?"],
    ),
    (
        "non-unit quaternion",
        f"{HEADER},qw,qx,qy,qz\n{ROW_A},1,0,0,0\n{ROW_B},0.9,0,0,0\n",
        {},
        ["line 3", "qw, qx, qy, qz", "norm 0.9"],
    ),
    ("partial quaternion", f"{HEADER},qw\n{ROW_A},1\n", {}, ["line 1", "'qx'"]),
    (
        "mapped column absent",
        f"{HEADER}\n{ROW_A}\n",
        {"mapping": "x=x1"},
        ["line 1", "'x1'", "for x"],
    ),
    (
        "one column read twice",
        f"{HEADER}\n{ROW_A}\n",
        {"mapping": "x=y"},
        ["line 1", "column 8", "'y'", "both x and y"],
    ),
    ("metres declared mm", GOOD, {"robot": True, "mapping": "unit=mm"}, ["line", "metres?"]),
]


@pytest.mark.parametrize(
    ("content", "options", "tokens"),
    [case[1:] for case in BAD_INPUTS],
    ids=[case[0] for case in BAD_INPUTS],
)
def test_bad_input_gives_one_line_naming_file_and_place(tmp_path, robot, content, options, tokens):
    path = write(tmp_path, content, "bad input.csv")
    options = dict(options)
    if options.pop("robot", False):
        options["robot"] = robot
    with pytest.raises(MeasurementError) as caught:
        read_measurements(path, **options)
    message = str(caught.value)
    assert "\n" not in message and "\r" not in message
    assert message.startswith(f"{path}: line ")
    for token in tokens:
        assert token in message, f"{token!r} not in {message!r}"
    assert "expected" in message


def test_the_fast_number_path_reads_what_the_cell_by_cell_path_reads(tmp_path, monkeypatch):
    import study.measurements._reader as measurements_module

    forms = ["1.", ".5", "+1e-3", "-0", "1.E5", "007", "-.25e+2", "3"]
    rows = [",".join(forms[(i + k) % len(forms)] for k in range(9)) for i in range(len(forms))]
    path = write(tmp_path, HEADER + "\n" + "\n".join(rows) + "\n")
    fast = read_measurements(path)
    monkeypatch.setattr(measurements_module, "_plain_numbers", lambda cells, decimal=".": None)
    slow = read_measurements(path)
    np.testing.assert_array_equal(fast.q, slow.q)
    np.testing.assert_array_equal(fast.positions_m, slow.positions_m)
    np.testing.assert_array_equal(np.signbit(fast.q), np.signbit(slow.q))  # -0 stays -0


def test_a_missing_file_is_a_measurement_error(tmp_path):
    with pytest.raises(MeasurementError, match="no such file"):
        read_measurements(tmp_path / "absent.csv")
    with pytest.raises(MeasurementError, match="is a directory"):
        read_measurements(tmp_path)


def test_a_bad_frame_is_refused(tmp_path):
    with pytest.raises(MeasurementError, match="did you mean 'base'"):
        read_measurements(write(tmp_path, GOOD), frame="bsae")


def test_quaternion_tolerance_is_the_stated_one(tmp_path):
    inside, outside = 1 + 0.9 * QUATERNION_NORM_TOL, 1 + 1.1 * QUATERNION_NORM_TOL
    path = write(tmp_path, f"{HEADER},qw,qx,qy,qz\n{ROW_A},{inside},0,0,0\n")
    assert len(read_measurements(path)) == 1
    path = write(tmp_path, f"{HEADER},qw,qx,qy,qz\n{ROW_A},{outside},0,0,0\n")
    with pytest.raises(MeasurementError, match="line 2"):
        read_measurements(path)


# --- Measurements ---------------------------------------------------------------------------
def test_subset_by_ints_and_mask(tmp_path):
    text = f"{HEADER}\n{ROW_A}\n{ROW_B}\n{ROW_A}\n"
    m = read_measurements(write(tmp_path, text))
    by_int = m.subset(np.array([2, 1]))
    np.testing.assert_array_equal(by_int.rows, [4, 3])
    assert by_int.duplicates == ()
    by_mask = m.subset(np.array([True, False, True]))
    np.testing.assert_array_equal(by_mask.rows, [2, 4])
    assert by_mask.duplicates == ((2, 4),)
    assert len(m.subset([])) == 0
    with pytest.raises(MeasurementError, match="mask"):
        m.subset(np.array([True, False]))
    with pytest.raises(MeasurementError, match="out of range"):
        m.subset([3])


def test_measurements_are_read_only_and_checked():
    m = Measurements.from_arrays(np.zeros((2, 6)), np.zeros((2, 3)))
    assert not m.q.flags.writeable and m.duplicates == ((2, 3),)
    with pytest.raises(MeasurementError, match="positions_m"):
        Measurements.from_arrays(np.zeros((2, 6)), np.zeros((3, 3)))
    with pytest.raises(MeasurementError, match="NaN"):
        Measurements.from_arrays(np.full((1, 6), np.nan), np.zeros((1, 3)))


def test_a_header_without_rows_gives_no_measurements(tmp_path):
    m = read_measurements(write(tmp_path, HEADER + "\n"))
    assert len(m) == 0 and m.q.shape == (0, 6) and m.positions_m.shape == (0, 3)


# --- mappings -------------------------------------------------------------------------------
def test_mapping_forms_agree(tmp_path):
    text = "q1=a,x=X,y=Y,z=Z,unit=mm,ignore=temp"
    from_cli = read_mapping(text)
    toml = tmp_path / "m.toml"
    toml.write_text(
        'unit = "mm"\nignore = ["temp"]\n[columns]\nq1 = "a"\nx = "X"\ny = "Y"\nz = "Z"\n'
    )
    table = {"q1": "a", "x": "X", "y": "Y", "z": "Z", "unit": "mm", "ignore": "temp"}
    from_dict = read_mapping(table)
    assert from_cli == read_mapping(toml) == read_mapping(str(toml)) == from_dict
    assert read_mapping(from_cli.as_cli_string()) == from_cli
    assert from_cli.scale_to_m == 1e-3 and from_cli.column("q2") == "q2"


def test_the_ready_figaroh_mapping():
    from_file = read_mapping(mappings_dir() / "figaroh_ur10e.toml")
    assert from_file == FIGAROH_UR10E_MAPPING == read_mapping("figaroh_ur10e")
    assert read_mapping(FIGAROH_UR10E_MAPPING.as_cli_string()) == FIGAROH_UR10E_MAPPING
    assert FIGAROH_UR10E_MAPPING.orientation == "rpy" and FIGAROH_UR10E_MAPPING.unit == "m"


BAD_MAPPINGS = [
    ("x=x1,unti=mm", ["item 2", "'unti'", "did you mean 'unit'"]),
    ("x=x1,x=x2", ["'x'", "twice"]),
    ("x=x1,y", ["item 2", "key=value"]),
    ("unit=cm", ["'unit'", "'cm'", "'m'"]),
    ("orientation=euler", ["'orientation'", "'euler'"]),
    ("roll=a,orientation=quaternion", ["'roll'", "rpy"]),
    ("x=a,y=a", ["'x'", "'y'", "'a'"]),
    ("rpy_convention=zyx", ["'rpy_convention'", "xyz-extrinsic"]),
    ("no_such_mapping", ["no_such_mapping", "figaroh_ur10e"]),
]


@pytest.mark.parametrize(("text", "tokens"), BAD_MAPPINGS, ids=[t for t, _ in BAD_MAPPINGS])
def test_bad_mapping_strings(text, tokens):
    with pytest.raises(MeasurementError) as caught:
        read_mapping(text)
    message = str(caught.value)
    assert "\n" not in message and message.startswith("mapping ")
    for token in tokens:
        assert token in message, f"{token!r} not in {message!r}"


BAD_MAPPING_FILES = [
    ('unit = "mm"\nuint = 3\n', ["'uint'", "did you mean 'unit'"]),
    ('[columns]\nq0 = "a"\n', ["'q0'", "expected a column key"]),  # q7.. name longer arms' joints
    ('x = "a"\n[columns]\nx = "b"\n', ["'x'", "twice"]),
    ("unit = \n", ["not valid TOML", "line 1"]),
    ('columns = "x"\n', ["'columns'"]),
    ("ignore = [1]\n", ["'ignore'"]),
    ('[columns]\nx = ""\n', ["'x'", "non-empty"]),
]


@pytest.mark.parametrize(
    ("text", "tokens"), BAD_MAPPING_FILES, ids=[t for t, _ in BAD_MAPPING_FILES]
)
def test_bad_mapping_files_name_the_file_and_key(tmp_path, text, tokens):
    path = tmp_path / "mapping.toml"
    path.write_text(text)
    with pytest.raises(MeasurementError) as caught:
        read_mapping(path)
    message = str(caught.value)
    assert "\n" not in message and str(path) in message
    for token in tokens:
        assert token in message, f"{token!r} not in {message!r}"


# --- the real FIGAROH UR10e file -------------------------------------------------------------
@needs_figaroh
@pytest.mark.parametrize(
    "mapping",
    ["figaroh_ur10e", FIGAROH_UR10E_MAPPING, FIGAROH_UR10E_MAPPING.as_cli_string()],
    ids=["name", "constant", "cli-string"],
)
def test_the_figaroh_ur10e_file_reads_with_its_mapping(robot, mapping):
    raw = np.loadtxt(FIGAROH_FILE, delimiter=",", skiprows=1)
    m = read_measurements(FIGAROH_FILE, mapping=mapping, robot=robot, frame="device")
    assert len(m) == FIGAROH_ROWS and m.duplicates == ()
    np.testing.assert_array_equal(m.rows, np.arange(2, FIGAROH_ROWS + 2))
    np.testing.assert_allclose(m.positions_m, raw[:, :3], atol=POSITION_TOL_M)
    np.testing.assert_allclose(m.q, raw[:, 6:], atol=ANGLE_TOL_RAD)
    np.testing.assert_allclose(np.linalg.norm(m.quaternions, axis=1), 1.0, atol=QUATERNION_TOL)


@needs_figaroh
def test_the_figaroh_file_is_in_a_device_frame(robot):
    with pytest.raises(MeasurementError, match="frame='device'"):
        read_measurements(FIGAROH_FILE, mapping="figaroh_ur10e", robot=robot)


@needs_figaroh
def test_the_figaroh_phi_columns_are_rpy_not_a_rotation_vector(robot):
    """Relative rotations between poses do not depend on the camera or marker frames.

    Every UR arm has the same joint axes, so the UR5 model gives the UR10e's rotations.
    """
    m = read_measurements(FIGAROH_FILE, mapping="figaroh_ur10e")
    fk = robot.tool_pose(m.q)[:, :3, :3]
    w, xyz = m.quaternions[:, :1], m.quaternions[:, 1:]
    as_rpy = Rotation.from_quat(np.hstack([xyz, w])).as_matrix()
    raw = np.loadtxt(FIGAROH_FILE, delimiter=",", skiprows=1)
    as_rotvec = Rotation.from_rotvec(raw[:, 3:6]).as_matrix()

    def gap(R):
        i, j = np.triu_indices(len(R), 1)
        angle = Rotation.from_matrix(np.transpose(R[i], (0, 2, 1)) @ R[j]).magnitude()
        model = Rotation.from_matrix(np.transpose(fk[i], (0, 2, 1)) @ fk[j]).magnitude()
        return np.median(np.abs(angle - model))

    assert gap(as_rpy) < FIGAROH_ROTATION_AGREEMENT_RAD
    assert gap(as_rotvec) > 10 * FIGAROH_ROTATION_AGREEMENT_RAD


# --- properties -----------------------------------------------------------------------------
TOKENS = st.sampled_from(
    [
        "0",
        "0.5",
        "-1.2e-3",
        "1e999",
        "nan",
        "inf",
        "",
        " ",
        "abc",
        '"',
        '"1"',
        "1_0",
        "\ufeff",
        "4.0",
        "900",
        "-0.0",
        "q1",
        "x",
        "qw",
        ";",
        "\t",
        "\r",
        "\x00",
        "é",
    ]
)
HEADERS = st.lists(
    st.sampled_from(
        ["q1", "q2", "q3", "q4", "q5", "q6", "x", "y", "z", "qw", "qx", "qy", "qz", "temp", ""]
    ),
    min_size=0,
    max_size=14,
)


@st.composite
def csv_like_bytes(draw):
    """Bytes close to a measurement file: a plausible header and rows of mixed tokens."""
    header = draw(st.one_of(st.just(HEADER.split(",")), HEADERS))
    width = len(header)
    row = st.lists(TOKENS, min_size=max(width - 1, 0), max_size=width + 1)
    rows = draw(st.lists(row, max_size=5))
    newline = draw(st.sampled_from(["\n", "\r\n"]))
    text = newline.join(",".join(r) for r in [header, *rows])
    prefix = draw(st.sampled_from([b"", b"\xef\xbb\xbf"]))
    return prefix + text.encode("utf-8")


def check_parses_or_refuses(data: bytes, **options) -> None:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "fuzz.csv"
        path.write_bytes(data)
        try:
            m = read_measurements(path, **options)
        except MeasurementError as error:
            assert "\n" not in str(error)
        else:
            assert m.q.shape == (len(m), 6) and np.all(np.isfinite(m.positions_m))


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.binary(max_size=400))
def test_any_bytes_parse_or_raise_a_measurement_error(data):
    check_parses_or_refuses(data)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(csv_like_bytes(), st.sampled_from(["base", "device"]), st.booleans())
def test_csv_like_bytes_parse_or_raise_a_measurement_error(data, frame, with_robot):
    check_parses_or_refuses(data, frame=frame, robot=load_robot("ur5") if with_robot else None)


def check_mapping_text(text: str) -> None:
    """As a string and as a TOML file, ``text`` gives a Mapping or a one-line error."""
    for attempt in ("string", "file"):
        try:
            if attempt == "string":
                result = read_mapping(text)
            else:
                with tempfile.TemporaryDirectory() as folder:
                    path = Path(folder) / "mapping.toml"
                    path.write_text(text, encoding="utf-8")
                    result = read_mapping(path)
        except MeasurementError as error:
            assert "\n" not in str(error)
        else:
            assert isinstance(result, Mapping)


@settings(max_examples=200, deadline=None)
@given(st.text(max_size=200))
def test_any_mapping_text_parses_or_raises_a_measurement_error(text):
    check_mapping_text(text)


MAPPING_LINES = st.sampled_from(
    [
        'unit = "mm"',
        'unit = "m"',
        "unit = 1",
        'orientation = "rpy"',
        'orientation = "none"',
        'rpy_convention = "zyx-intrinsic"',
        'ignore = ["a"]',
        'ignore = "*"',
        "[columns]",
        'x = "x1"',
        'roll = "r"',
        'qw = "w"',
        'q9 = "a"',
        "x = 3",
        'description = "d"',
        "[other]",
        "columns = 2",
        'x = "x1"\ny = "x1"',
    ]
)


@settings(max_examples=200, deadline=None)
@given(st.lists(MAPPING_LINES, max_size=6))
def test_toml_like_mappings_parse_or_raise_a_measurement_error(lines):
    check_mapping_text("\n".join(lines) + "\n")
