"""Study configs: the loader's one-line refusals, sweep expansion, and a fuzzed loader.

Whatever bytes a config file holds, ``load_config`` either gives a config or raises a
:class:`study.errors.StudyError` whose message is one line naming the file; never
anything else.
"""

from __future__ import annotations

import dataclasses
import shutil
import tempfile
import typing
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from study.errors import ConfigError, StudyError
from study.experiment import (
    SECTIONS,
    StudyConfig,
    expand_grid,
    grid_label,
    load_config,
    parse_config,
    resolve_config_path,
)
from study.resources import configs_dir

REPO = Path(__file__).resolve().parents[2]
PAPER = REPO / "configs" / "paper.toml"


def write(tmp_path: Path, text: str, name: str = "study.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def refusal(path: Path) -> str:
    """The message of the ConfigError that loading ``path`` raises, checked to be one line."""
    with pytest.raises(ConfigError) as info:
        load_config(path)
    message = str(info.value)
    assert "\n" not in message and message == message.strip()
    assert str(path) in message
    return message


# --- the loader -----------------------------------------------------------------------
def test_paper_config_loads():
    config = load_config(PAPER)
    assert config.name == "paper" and config.device.poses == 50 and config.source == str(PAPER)
    assert expand_grid(config) == [config]


def test_unknown_key_suggests_the_nearest(tmp_path):
    message = refusal(write(tmp_path, "[device]\nnosie_mm = 0.02\n"))
    assert "[device]: unknown key 'nosie_mm'; did you mean 'noise_mm'?" in message


def test_unknown_section_suggests_the_nearest(tmp_path):
    message = refusal(write(tmp_path, "[devise]\nposes = 30\n"))
    assert "unknown key 'devise'; did you mean 'device'?" in message


def test_unknown_key_without_a_near_one_lists_the_valid_keys(tmp_path):
    message = refusal(write(tmp_path, "[ga]\nzzzzzz = 1\n"))
    assert "unknown key 'zzzzzz'; valid keys: bound, crossover_probability" in message


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ('[device]\nposes = "many"\n', "[device]: key 'poses': expected int, found str 'many'"),
        ("[device]\nposes = 30.0\n", "[device]: key 'poses': expected int, found float 30.0"),
        ("[experiment]\nscene = 1\n", "[experiment]: key 'scene': expected bool, found int 1"),
        ("[device]\nnoise_mm = true\n", "key 'noise_mm': expected float, found bool True"),
        ("[device]\nnoise_mm = nan\n", "key 'noise_mm': expected float, found float nan"),
        ("seed = 1.5\n", "key 'seed': expected int, found float 1.5"),
        ("truth = 5\n", "[truth]: expected a table, found int"),
        ("workers = [1, 2]\n", "key 'workers': expected int, found list [1, 2]"),
        ("seed = []\n", "key 'seed': an empty list sweeps nothing"),
        ("[device]\nposes = []\n", "key 'poses': an empty list sweeps nothing"),
        ("[device]\nnoise_mm = [1, 1.0]\n", "key 'noise_mm': 1.0 is listed twice"),
        ("seed = [3, 3]\n", "key 'seed': 3 is listed twice; expected distinct values"),
        ("[calibration]\nprior_length_mm = -1\n", "key 'prior_length_mm': expected a value > 0"),
        ("[calibration]\nprior_angle_deg = 1e300\n", "key 'prior_angle_deg': expected at most 180"),
        ("[device]\nnoise_mm = 1e300\n", "key 'noise_mm': expected at most 1000, found 1e+300"),
        ("[device]\nnoise_mm = -0.1\n", "key 'noise_mm': expected a value >= 0, found -0.1"),
        ("[ga]\npopulation = 1\n", "key 'population': expected at least 2, found 1"),
        ("[ga]\ngenerations = 0\n", "key 'generations': expected a value > 0, found 0"),
        ("[ga]\nmutation_probability = 1.5\n", "expected a fraction in [0, 1], found 1.5"),
        ('[calibration]\nmethod = "pso"\n', "key 'method': expected one of ga, lm, ga+lm"),
        ('[calibration]\ncompare_models = ["x"]\n', "key 'compare_models': unknown model 'x'"),
        ("[experiment]\ntargets_mm = {}\n", "key 'targets_mm': expected at least one target"),
        ("[experiment]\ntargets_mm = {A = [1, 2]}\n", "key 'targets_mm.A': expected [x, y, z]"),
        ("[camera]\nwidth = 5\n", "[camera] unknown key 'width'; did you mean 'width_px'?"),
        ("camera = 3\n", "[camera] must be a table"),
    ],
    ids=lambda v: v.split("\n")[-2] if "\n" in v else None,
)
def test_bad_values_are_one_line_config_errors(tmp_path, text, expected):
    assert expected in refusal(write(tmp_path, text))


def test_missing_file(tmp_path):
    missing = tmp_path / "nope.toml"
    with pytest.raises(
        ConfigError,
        match=r"nope.toml: config file not found \(nor a shipped config: .*paper_payload",
    ) as info:
        load_config(missing)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    "name", ["paper_payload", "paper_payload.toml", "configs/paper_payload.toml"]
)
def test_a_shipped_config_by_name_from_any_folder(tmp_path, monkeypatch, name):
    """From a folder with no configs/ in it, the shipped config is found by name."""
    monkeypatch.chdir(tmp_path)
    path = resolve_config_path(name)
    assert path == configs_dir() / "paper_payload.toml"
    assert load_config(name) == load_config(path)


def test_a_file_in_the_working_folder_comes_first(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "configs").mkdir()
    mine = tmp_path / "configs" / "paper_payload.toml"
    mine.write_text((configs_dir() / "paper.toml").read_text())
    assert resolve_config_path("configs/paper_payload.toml") == Path("configs/paper_payload.toml")


def test_a_folder_is_not_a_config(tmp_path):
    with pytest.raises(ConfigError, match="config file not found"):
        load_config(tmp_path)


@pytest.mark.parametrize(
    ("data", "expected"),
    [
        (b"[device\nposes = 3\n", "not valid TOML: Expected ']'"),
        (b"poses = \n", "not valid TOML"),
        (b"\xff\xfe[device]\n", "not UTF-8 text"),
        (b"a = " + b"[" * 5000 + b"]" * 5000 + b"\n", "not valid TOML: arrays or tables nested"),
    ],
    ids=["unclosed-table", "no-value", "not-utf8", "deep-nesting"],
)
def test_malformed_files(tmp_path, data, expected):
    path = tmp_path / "study.toml"
    path.write_bytes(data)
    assert expected in refusal(path)


# --- sweeps ---------------------------------------------------------------------------
def test_sweep_expands_into_every_combination(tmp_path):
    text = PAPER.read_text(encoding="utf-8")
    text = text.replace("noise_mm = 0.02", "noise_mm = [0.01, 0.02]")
    text = text.replace("poses = 50 ", "poses = [30, 50] ", 1)
    base = load_config(write(tmp_path, text))
    assert base.device.noise_mm == [0.01, 0.02] and base.device.poses == [30, 50]
    grid = expand_grid(base)
    assert [(c.device.poses, c.device.noise_mm) for c in grid] == [
        (30, 0.01),
        (30, 0.02),
        (50, 0.01),
        (50, 0.02),
    ]
    assert [grid_label(c, base) for c in grid] == [
        "poses=30,noise_mm=0.01",
        "poses=30,noise_mm=0.02",
        "poses=50,noise_mm=0.01",
        "poses=50,noise_mm=0.02",
    ]
    for point in grid:  # everything not swept is the base's
        assert point.calibration == base.calibration and point.ga == base.ga
        assert point.seed == base.seed and point.experiment == base.experiment
        assert expand_grid(point) == [point]


def test_top_level_seed_sweep(tmp_path):
    base = load_config(write(tmp_path, "seed = [1, 2, 3]\n"))
    grid = expand_grid(base)
    assert [c.seed for c in grid] == [1, 2, 3]
    assert [grid_label(c, base) for c in grid] == ["seed=1", "seed=2", "seed=3"]


def test_no_sweep_is_one_point_labelled_run():
    config = load_config(PAPER)
    assert grid_label(config, config) == "run"


# --- the fuzzed loader ----------------------------------------------------------------
def _section_keys() -> dict[str, list[str]]:
    out = {}
    for name, kind in typing.get_type_hints(StudyConfig).items():
        if dataclasses.is_dataclass(kind):
            out[name] = [f.name for f in dataclasses.fields(kind)]
    out["camera"] = ["width_px", "height_px", "focal_px", "grid", "sigma_px", "center_xy_m"]
    return out


SECTION_KEYS = _section_keys()
TOP_KEYS = [k for k in SECTIONS if k not in SECTION_KEYS and k != "source"]
ALL_KEYS = sorted({k for keys in SECTION_KEYS.values() for k in keys} | set(TOP_KEYS))
WORDS = ["ga", "lm", "ga+lm", "dh", "complete", "ik", "first-order", "soft_l1", "ur5", "x", ""]

scalars = st.one_of(
    st.integers(min_value=-(2**63), max_value=2**63 - 1).map(str),
    st.sampled_from(["0", "1", "2", "-1", "1_000", "0x10", "0o7", "+3"]),
    st.floats(allow_nan=True, allow_infinity=True)
    .map(repr)
    .map(lambda s: {"nan": "nan", "inf": "inf", "-inf": "-inf"}.get(s, s)),
    st.sampled_from(["1e300", "-1e-300", "-0.0", "0.5", "1.0", "nan", "-inf", "1e999"]),
    st.sampled_from(["true", "false", "1979-05-27", "07:32:00", "1979-05-27T07:32:00Z"]),
    st.sampled_from(WORDS).map(lambda w: f'"{w}"'),
    st.text(max_size=8).map(lambda s: '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'),
)
values = st.recursive(
    scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4).map(lambda v: "[" + ", ".join(v) + "]"),
        st.dictionaries(st.sampled_from(["A", "B", *ALL_KEYS[:5]]), inner, max_size=3).map(
            lambda d: "{" + ", ".join(f"{k} = {v}" for k, v in d.items()) + "}"
        ),
    ),
    max_leaves=6,
)
keys = st.one_of(st.sampled_from(ALL_KEYS), st.sampled_from(["nosie_mm", "robots", "a.b", '"q"']))
headers = st.one_of(
    st.sampled_from([f"[{s}]" for s in SECTION_KEYS]),
    st.sampled_from(["[nope]", "[device.sub]", "[[device]]", "[experiment.targets_mm]", "["]),
)
lines = st.one_of(
    st.tuples(keys, values).map(lambda kv: f"{kv[0]} = {kv[1]}"),
    headers,
    st.text(max_size=20),
    st.just(""),
)
toml_ish = (
    st.lists(lines, max_size=12).map("\n".join).map(lambda s: s.encode("utf-8", "surrogatepass"))
)
config_bytes = st.one_of(
    toml_ish,
    st.binary(max_size=200),
    st.sampled_from([PAPER.read_bytes()]).flatmap(
        lambda paper: st.integers(0, len(paper)).map(lambda cut: paper[:cut])
    ),
)


@pytest.fixture(scope="module")
def scratch():
    folder = Path(tempfile.mkdtemp(prefix="study-config-fuzz-"))
    yield folder
    shutil.rmtree(folder, ignore_errors=True)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=config_bytes)
def test_any_bytes_load_or_give_a_study_error(scratch, data):
    path = scratch / "fuzz.toml"
    path.write_bytes(data)
    try:
        config = load_config(path)
    except StudyError as error:
        message = str(error)
        assert message and "\n" not in message
        assert str(path) in message, message
        return
    assert isinstance(config, StudyConfig)
    grid = expand_grid(config)
    assert grid and all(isinstance(point, StudyConfig) for point in grid)
    labels = [grid_label(point, config) for point in grid]
    assert len(set(labels)) == len(labels), labels  # one folder per grid point


@settings(max_examples=50, deadline=None)
@given(table=st.dictionaries(st.sampled_from([*TOP_KEYS, *SECTION_KEYS, "zz"]), st.integers()))
def test_parse_config_of_any_table(table):
    """parse_config directly, on tables TOML cannot write (e.g. a section given as an int)."""
    try:
        parse_config(table, "<table>")
    except StudyError as error:
        assert "<table>" in str(error)
