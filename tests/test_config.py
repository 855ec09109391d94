"""roadest.config without Snakemake: loading and merging as ``--configfile`` does, the schema
and semantic checks (every bad config of tests/bad_configs.py gives one line naming the key
and the allowed range; tests/test_reliability.py checks that the workflow prints the same
line), the read-only view, and the small checks the command line shares."""

import copy
import math
from pathlib import Path

import pytest
import yaml

from bad_configs import BAD
from roadest import config, vehicle

ROOT = Path(__file__).resolve().parents[1]
TINY = ROOT / "tests/config/tiny.yaml"


def tiny() -> dict:
    return yaml.safe_load(TINY.read_text())


@pytest.mark.parametrize("name, change, words", BAD, ids=[b[0] for b in BAD])
def test_each_bad_config_gives_one_line_naming_key_and_range(name, change, words, monkeypatch):
    monkeypatch.chdir(ROOT)  # profile paths are relative to the project, as in the workflow
    cfg = tiny()
    change(cfg)
    with pytest.raises(config.ConfigError) as exc:
        config.validate(cfg)
    msg = str(exc.value)
    assert "\n" not in msg
    for w in words:
        assert w in msg, (w, msg)


def test_the_default_and_the_tiny_config_pass():
    default = config.load()
    assert default.n_samples == 500
    assert set(default.studies) == {"uncertainty", "speed", "noise", "realism"}
    assert (
        default.studies["realism"].conditions[0] == "paper" and "damper_1to3" in default.conditions
    )
    small = config.load([TINY])
    listed = yaml.safe_load(TINY.read_text())["estimators"]
    assert small.n_samples == 2 and small.estimators == tuple(listed)


def test_overlays_merge_like_configfile(tmp_path):
    """Mappings merge key by key (recursively); lists and numbers are replaced."""
    over = tmp_path / "over.yaml"
    over.write_text(
        "nominal_car: {m1: 400}\nstudies: {noise: {snr_db: [9.5, 20]}}\nestimators: [wiener]\n"
    )
    base = yaml.safe_load((ROOT / "config/config.yaml").read_text())
    cfg = config.load([over])
    assert cfg["nominal_car"]["m1"] == 400
    assert cfg["nominal_car"]["k1"] == base["nominal_car"]["k1"]  # kept
    assert cfg["studies"]["noise"]["snr_db"] == (9.5, 20)  # replaced, not appended
    assert cfg["studies"]["noise"]["road_classes"] == tuple(
        base["studies"]["noise"]["road_classes"]
    )
    assert cfg["studies"]["speed"] == config.frozen(base["studies"]["speed"])
    assert cfg.estimators == ("wiener",)
    # the pure merge, on its own
    assert config.merge({"a": {"b": 1, "c": [1, 2]}}, {"a": {"c": [3]}, "d": 0}) == {
        "a": {"b": 1, "c": [3]},
        "d": 0,
    }


def test_the_view_is_typed_and_read_only():
    cfg = config.load([TINY])
    assert isinstance(cfg.nominal_car, vehicle.QuarterCar) and cfg.nominal_car.m1 == 372.0
    assert cfg.studies["noise"].snr_db == (3.5, 9.5)
    assert math.isinf(cfg.studies["speed"].snr_db[0])
    assert cfg.band_cycles_per_m == (0.05, 1.0)
    with pytest.raises(TypeError):
        cfg["studies"]["noise"]["snr_db"] = [1]
    with pytest.raises(TypeError):
        cfg["nominal_car"]["m1"] = 1
    with pytest.raises(AttributeError):
        cfg.dt = 0.1
    plain = cfg.to_dict()
    plain["nominal_car"]["m1"] = 1  # a copy: the view is unchanged
    assert cfg["nominal_car"]["m1"] == 372
    assert config.validate(plain).nominal_car.m1 == 1


def test_validate_does_not_change_its_input():
    cfg = tiny()
    before = copy.deepcopy(cfg)
    config.validate(cfg)
    assert cfg == before


@pytest.mark.parametrize(
    "text, words",
    [("a: [1, 2", "not valid YAML"), ("- 1\n- 2\n", "must be a YAML mapping, got list")],
)
def test_unreadable_config_files(tmp_path, text, words):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(config.ConfigError, match=words):
        config.load([path])
    with pytest.raises(config.ConfigError, match="cannot read"):
        config.load([tmp_path / "missing.yaml"])


def test_shared_checks():
    assert config.check_snr_db("inf", "snr") == math.inf
    assert config.check_snr_db(9.5) == 9.5
    for bad in ("loud", -math.inf, math.nan, None):
        with pytest.raises(config.ConfigError, match="a number of dB or inf"):
            config.check_snr_db(bad, "snr")
    assert config.check_speed(54) == 54.0
    for bad in (0, -5, math.inf, "fast"):
        with pytest.raises(config.ConfigError, match="> 0 km/h"):
            config.check_speed(bad)
    assert config.check_sensors(["a1", "deflection"]) == ("a1", "deflection")
    for bad, words in (
        (["a3"], "one of a1, a2, deflection"),
        (["a1", "a1"], "at most once"),
        ([], "non-empty"),
    ):
        with pytest.raises(config.ConfigError, match=words):
            config.check_sensors(bad)
    car = config.check_car({"m1": 372, "m2": 59, "k1": 36540, "k2": 242000, "c1": 3300})
    assert car == vehicle.PAPER_CAR
    with pytest.raises(config.ConfigError, match="missing c1; unknown c3"):
        config.check_car({"m1": 372, "m2": 59, "k1": 36540, "k2": 242000, "c3": 1})
    with pytest.raises(config.ConfigError, match="m1 must be a finite number > 0 kg, got -1"):
        config.check_car({"m1": -1, "m2": 59, "k1": 36540, "k2": 242000, "c1": 3300})
    # the time-step bound: a tenth of the wheel-hop period (an independent eigen-analysis)
    m1, m2, k1, k2 = 372.0, 59.0, 36540.0, 242000.0
    import numpy as np

    w2 = np.linalg.eigvals(np.linalg.solve(np.diag([m1, m2]), [[k1, -k1], [-k1, k1 + k2]]))
    bound = 0.1 * 2 * math.pi / math.sqrt(w2.real.max())
    assert config.check_dt(0.9 * bound, [vehicle.PAPER_CAR]) == pytest.approx(0.9 * bound)
    with pytest.raises(config.ConfigError, match="must be <="):
        config.check_dt(1.1 * bound, [vehicle.PAPER_CAR])


REPORT_INPUTS = [
    # what the report's tables and figures rely on, checked once here (the report does not
    # check the config again): (id, change, words of the one error line)
    ("empty speeds", lambda c: c["studies"]["speed"].update(speeds_kmh=[]), ["speeds_kmh"]),
    (
        "condition twice",
        lambda c: c["studies"]["realism"].update(conditions=["paper", "paper"]),
        ["studies.realism.conditions"],
    ),
    ("no condition", lambda c: c["studies"]["realism"].update(conditions=[]), ["conditions"]),
    (
        "description not text",
        lambda c: c["conditions"]["iso_w3"].update(description=3),
        ["conditions.iso_w3.description", "3"],
    ),
]


@pytest.mark.parametrize("name, change, words", REPORT_INPUTS, ids=[r[0] for r in REPORT_INPUTS])
def test_the_config_check_covers_what_the_report_reads(name, change, words):
    cfg = tiny()
    change(cfg)
    with pytest.raises(config.ConfigError) as exc:
        config.validate(cfg)
    for w in words:
        assert w in str(exc.value), (w, str(exc.value))
