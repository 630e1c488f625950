"""The mapping keys for files as they come: delimiter, decimal, angle_unit, summed points,
stated σ, temperature and time; the three shipped real-file mappings."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from helpers import SHARED_DATA, needs_data

from study import load_robot
from study.errors import MeasurementError
from study.measurements import Measurements, read_mapping, read_measurements

HEADER = "q1;q2;q3;q4;q5;q6;x;y;z"
ROWS = ["0,1;-1,0;1,0;0;1,5;0;500;100;300", "0,2;-1,1;1,0;0;1,5;0;400;200;300"]
SEMI = "delimiter=;,decimal=comma,unit=mm"


def write(folder: Path, text: str, name: str = "poses.csv") -> Path:
    path = folder / name
    path.write_text(text, encoding="utf-8", newline="")
    return path


def refused(path: Path, *tokens: str, **options) -> str:
    with pytest.raises(MeasurementError) as caught:
        read_measurements(path, **options)
    message = str(caught.value)
    assert "\n" not in message and message.startswith(f"{path}: ")
    for token in tokens:
        assert token in message, (token, message)
    return message


def test_semicolons_and_decimal_commas_read_as_points(tmp_path):
    path = write(tmp_path, "\n".join([HEADER, *ROWS]) + "\n")
    m = read_measurements(path, mapping=SEMI)
    assert m.q[0].tolist() == [0.1, -1.0, 1.0, 0.0, 1.5, 0.0]
    assert m.positions_m.tolist() == [[0.5, 0.1, 0.3], [0.4, 0.2, 0.3]]
    assert m.rows.tolist() == [2, 3]
    tab = write(
        tmp_path, HEADER.replace(";", "\t") + "\n0.1\t-1\t1\t0\t1.5\t0\t0.5\t0.1\t0.3\n", "t.csv"
    )
    assert read_measurements(tab, mapping="delimiter=tab").q.shape == (1, 6)


def test_a_decimal_comma_file_read_without_the_keys_says_what_it_looks_like(tmp_path):
    path = write(tmp_path, "\n".join([HEADER, *ROWS]) + "\n")
    refused(
        path,
        "line 1: missing column 'q1'",
        "the file looks ';'-separated with decimal commas (e.g. '0,1')",
        "declare delimiter = ';' and decimal = ','",
    )
    # the delimiter alone: the first decimal-comma cell is named, line and column
    refused(
        path,
        "line 2, column 'q1': found '0,1'; expected a decimal number in rad",
        "looks like a decimal comma? declare decimal = ','",
        mapping="delimiter=;",
    )
    # declared decimal comma, a point found
    bad = write(
        tmp_path, "\n".join([HEADER, ROWS[0], ROWS[1].replace("400", "400.5")]) + "\n", "b.csv"
    )
    refused(bad, "line 3, column 'x': found '400.5'", "with a decimal comma", mapping=SEMI)


def test_a_decimal_comma_needs_another_delimiter():
    with pytest.raises(MeasurementError, match="'decimal': ',' is also the delimiter"):
        read_mapping({"decimal": ","})
    with pytest.raises(MeasurementError, match="key 'delimiter': found ':'"):
        read_mapping({"delimiter": ":"})


def test_ignored_columns_may_hold_anything(tmp_path):
    head = "Timestamp;" + HEADER + ";Goal x"
    rows = [f"2,02011E+13;{row};-0,000181978" for row in ROWS]
    path = write(tmp_path, "\n".join([head, *rows]) + "\n")
    m = read_measurements(path, mapping=SEMI + ",ignore=Timestamp,ignore=Goal x")
    assert len(m) == 2
    refused(path, "line 1, column 1: unknown column 'Timestamp'", mapping=SEMI + ",ignore=Goal x")


def test_angle_unit_deg_reads_joints_in_degrees_and_checks_limits_in_degrees(tmp_path):
    head = "q1,q2,q3,q4,q5,q6,x,y,z"
    good = write(tmp_path, f"{head}\n90,-45,30,0,180,0,0.5,0.1,0.3\n")
    m = read_measurements(good, mapping="angle_unit=deg", robot=load_robot("ur5"))
    np.testing.assert_allclose(m.q[0], np.deg2rad([90, -45, 30, 0, 180, 0]), rtol=0, atol=1e-15)
    bad = write(tmp_path, f"{head}\n90,-45,400,0,180,0,0.5,0.1,0.3\n", "bad.csv")
    message = refused(
        bad,
        "line 2, column 'q3': found 400 deg; expected within the URDF limits [-180, 180] deg",
        mapping="angle_unit=deg",
        robot=load_robot("ur5"),
    )
    assert "looks like degrees" not in message
    # read as rad, the same file gets the degrees hint naming the key
    deg = write(tmp_path, f"{head}\n90,-45,30,0,100,0,0.5,0.1,0.3\n", "deg.csv")
    refused(deg, "looks like degrees? expected rad, or angle_unit = 'deg'", robot=load_robot("ur5"))
    with pytest.raises(MeasurementError, match="key 'angle_unit': found 'degree'"):
        read_mapping("angle_unit=degree")


def test_a_point_given_as_target_plus_difference(tmp_path):
    head = "step,x_t,y_t,z_t,x_dif,y_dif,z_dif,q1,q2,q3,q4,q5,q6"
    rows = ["0,500,100,300,1.5,-2,0.25,0.1,-1,1,0,1.5,0", "1,400,200,300,-1,1,1,0.2,-1.1,1,0,1.5,0"]
    path = write(tmp_path, "\n".join([head, *rows]) + "\n")
    toml = tmp_path / "m.toml"
    toml.write_text(
        'unit = "mm"\nignore = ["step"]\nx = ["x_t", "x_dif"]\ny = ["y_t", "y_dif"]\n'
        'z = ["z_t", "z_dif"]\n',
        encoding="utf-8",
    )
    cli = "x=x_t+x_dif,y=y_t+y_dif,z=z_t+z_dif,unit=mm,ignore=step"
    for mapping in (toml, cli):
        m = read_measurements(path, mapping=mapping)
        np.testing.assert_allclose(m.positions_m, [[0.5015, 0.098, 0.30025], [0.399, 0.201, 0.301]])
    assert read_mapping(cli).as_cli_string().startswith("x=x_t+x_dif,y=y_t+y_dif")
    bad = write(
        tmp_path,
        "\n".join([head, rows[0], rows[1].replace(",-1,1,1,", ",-1,abc,1,")]) + "\n",
        "b.csv",
    )
    refused(
        bad, "line 3, column 'y_dif' (y): found 'abc'; expected a decimal number in mm", mapping=cli
    )
    refused(path, "line 1: missing column 'z_err' for z", mapping=cli.replace("z_dif", "z_err"))
    with pytest.raises(MeasurementError, match="key 'q1': found"):
        read_mapping({"q1": ["a", "b"]})


def test_stated_sigma_temperature_and_time_are_read_and_carried(tmp_path):
    head = "q1,q2,q3,q4,q5,q6,x,y,z,sdx,sdy,sdz,temp,t"
    rows = [
        "0.1,-1,1,0,1.5,0,500,100,300,0.01,0.02,0.03,21.5,0",
        "0.2,-1.1,1,0,1.5,0,400,200,300,0.04,0.05,0.06,21.7,12.5",
    ]
    path = write(tmp_path, "\n".join([head, *rows]) + "\n")
    mapping = "sx=sdx,sy=sdy,sz=sdz,temperature_c=temp,time_s=t,unit=mm"
    m = read_measurements(path, mapping=mapping)
    np.testing.assert_allclose(m.position_std_m, [[1e-5, 2e-5, 3e-5], [4e-5, 5e-5, 6e-5]])
    assert m.temperature_c.tolist() == [21.5, 21.7] and m.time_s.tolist() == [0.0, 12.5]
    picked = m.subset(np.array([1]))
    assert picked.position_std_m.tolist() == [m.position_std_m[1].tolist()]
    assert picked.temperature_c.tolist() == [21.7] and picked.time_s.tolist() == [12.5]
    assert read_measurements(path, mapping="unit=mm,ignore=*").position_std_m is None
    zero = write(
        tmp_path, "\n".join([head, rows[0], rows[1].replace(",0.05,", ",0,")]) + "\n", "z.csv"
    )
    refused(
        zero,
        "line 3, column 'sdy' (sy): found 0 mm; expected a standard deviation > 0 mm",
        mapping=mapping,
    )
    nan = write(
        tmp_path, "\n".join([head, rows[0].replace(",0.01,", ",nan,"), rows[1]]) + "\n", "n.csv"
    )
    refused(
        nan, "line 2, column 'sdx' (sx): found 'nan'; expected a finite number", mapping=mapping
    )
    with pytest.raises(MeasurementError, match="key 'sx' is given without 'sy', 'sz'"):
        read_mapping("sx=sdx")
    with pytest.raises(MeasurementError, match="position_std_m of y is -1"):
        Measurements.from_arrays(m.q, m.positions_m, position_std_m=[[1, -1, 1], [1, 1, 1]])


JACOBI_UR5 = "jacobi_ur5_lasertracker_grid.csv"
JACOBI_WAM = "jacobi_wam_lasertracker_grid.csv"
LANDGRAF = "landgraf_ur10_leica_series_c_random_poses.csv"


@needs_data(JACOBI_UR5)
def test_the_jacobi_ur5_grid_reads_as_it_comes():
    m = read_measurements(
        SHARED_DATA / JACOBI_UR5, mapping="jacobi_ur5", robot=load_robot("ur5"), frame="device"
    )
    raw = np.loadtxt(SHARED_DATA / JACOBI_UR5, delimiter=",", skiprows=1)
    assert len(m) == 1000 and m.rows.tolist() == list(range(2, 1002))
    np.testing.assert_allclose(m.q, np.deg2rad(raw[:, 7:13]), rtol=0, atol=1e-15)
    np.testing.assert_allclose(
        m.positions_m, (raw[:, 1:4] + raw[:, 4:7]) * 1e-3, rtol=0, atol=1e-15
    )


@needs_data(JACOBI_WAM)
def test_the_jacobi_wam_grid_reads_as_it_comes():
    m = read_measurements(SHARED_DATA / JACOBI_WAM, mapping="jacobi_wam", frame="device")
    raw = np.loadtxt(SHARED_DATA / JACOBI_WAM, delimiter=",", skiprows=1)
    assert len(m) == 216 and m.q.shape == (216, 7) and m.rows[-1] == 217
    np.testing.assert_allclose(m.q, np.deg2rad(raw[:, 7:14]), rtol=0, atol=1e-15)
    np.testing.assert_allclose(
        m.positions_m, (raw[:, 1:4] + raw[:, 4:7]) * 1e-3, rtol=0, atol=1e-15
    )


@needs_data(LANDGRAF)
def test_the_landgraf_ur10_series_reads_as_it_comes():
    m = read_measurements(SHARED_DATA / LANDGRAF, mapping="landgraf_ur10", frame="device")
    text = (SHARED_DATA / LANDGRAF).read_text(encoding="utf-8").replace(",", ".")
    raw = np.genfromtxt(text.splitlines()[1:], delimiter=";")
    assert len(m) == 2773 and m.rows[-1] == 2774
    np.testing.assert_array_equal(m.q, raw[:, 7:13])
    np.testing.assert_allclose(m.positions_m, raw[:, [14, 16, 18]] * 1e-3, rtol=0, atol=1e-15)
    np.testing.assert_allclose(m.position_std_m, raw[:, [15, 17, 19]] * 1e-3, rtol=0, atol=1e-18)
    np.testing.assert_array_equal(m.temperature_c, raw[:, 13])
    assert m.time_s is None
    # read without the mapping: one line saying what the file looks like
    with pytest.raises(MeasurementError, match="looks ';'-separated with decimal commas"):
        read_measurements(SHARED_DATA / LANDGRAF, frame="device")
