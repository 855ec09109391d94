"""The half-car conditions and the calibrated estimator of the realism study (Table 9)."""

from __future__ import annotations

import numpy as np
import pytest

from roadest import config, estimators, halfcar
from roadest.study import (
    chain,
    design,
    halfcars,
    jobs,
    reference_drives,
    reference_inputs,
    seeds,
    settings,
)

TINY = "tests/config/tiny.yaml"


def _overlay(tmp_path, text):
    p = tmp_path / "o.yaml"
    p.write_text(text)
    return [TINY, str(p)]


@pytest.mark.parametrize(
    "car, words",
    [
        ("{model: halfcar, x_phone: 9}", "x_phone must be a number in"),
        ("{model: halfcar, wheels: 3}", "unknown key(s) wheels"),
        ("{model: halfcar, holder_hz: 500}", "holder_hz must be in"),
        ("{x_phone: 0.9}", "add model: halfcar"),
        ("{model: halfcar, preset: truck}", "preset"),
    ],
)
def test_a_bad_half_car_condition_is_one_line(tmp_path, car, words):
    paths = _overlay(tmp_path, f"conditions:\n  phone_x: {{car: {car}}}\n")
    with pytest.raises(config.ConfigError) as err:
        config.load(paths)
    assert words in str(err.value) and "\n" not in str(err.value)


def test_the_half_car_records_a1_as_halfcar_simulate_on_the_stored_road():
    """The independent reference: halfcar.simulate (tested against lsim elsewhere) of the
    sample's half-car (the preset scaled by the sample's factors, with the sample's own
    geometry) on the stored road."""
    cfg = config.load([TINY])
    cell = design.Cell("C", "mkc", 60.0, 54.0, 9.5, "phone_dashboard")
    sim = chain.simulate(cfg, cell, [0, 1])
    assert set(sim.responses) == {"a1"} and set(sim.observed) == {"a1"}
    draws = seeds.standard_draws(cfg.seed, [0, 1], "uniform")
    f, _ = seeds.variation_factors(draws, "mkc", 60.0, "uniform")
    for i in range(2):
        car = halfcar.SEDAN.replace(
            m_body=710 * f["m1"][i], i_pitch=1215 * f["m1"][i], k_front=25200 * f["k1"][i],
            k_rear=25600 * f["k1"][i], c_front=1900 * f["c1"][i], c_rear=1700 * f["c1"][i],
            **halfcars.geometry(halfcar.SEDAN, cfg.seed, [i])[0],
        )  # fmt: skip
        road = sim.road[i].astype(float)
        n = sim.responses["a1"].shape[1]
        ref = halfcar.simulate(car, road, cfg.dx_m, sim.speed * cfg.dt * np.arange(n), cfg.dt)
        err = np.max(np.abs(sim.responses["a1"][i] - ref.phone)) / np.max(np.abs(ref.phone))
        assert err < 1e-5  # float32 storage: measured 6e-8


def test_calibrated_never_sees_the_scored_road_and_its_reference_differs(monkeypatch):
    cfg = config.load([TINY])
    cell = design.Cell("C", "mkc", 60.0, 54.0, 9.5, "phone_dashboard")
    sim = chain.simulate(cfg, cell, [0])
    rjob = jobs.ResponsesJob.of(
        settings.responses_settings(cfg, "C", cell.condition, "mkc", 60, 54, 0)
    )
    ref = reference_inputs.references(rjob, {}, 9.5, np.array([0]))
    seen = {}
    real = estimators.get("calibrated").func

    def probe(observed, dt, speed, car, truth=None, **options):
        seen["truth"] = truth
        return real(observed, dt, speed, car, truth, **options)

    monkeypatch.setitem(
        estimators.REGISTRY, "calibrated", estimators.get("calibrated").__class__(
            **{**estimators.get("calibrated").__dict__, "func": probe}
        ),
    )  # fmt: skip
    road = estimators.estimate(
        "calibrated", {"a1": sim.observed["a1"].astype(float)}, sim.dt, sim.speed,
        cfg.nominal_car, reference=ref,
    )  # fmt: skip
    assert seen["truth"] is None and np.all(np.isfinite(road))
    assert not estimators.is_oracle("calibrated")
    scored = sim.road[0].astype(float)
    other = ref["road"][0][: scored.size]
    gap = np.max(np.abs(scored[200 : other.size] - other[200:]))  # past the shared taper
    assert gap > 0.5 * np.std(scored)  # another road: its own seed stream
    assert not np.allclose(
        reference_drives.road(cfg.seed, 0, cfg.dx_m)[: scored.size], scored[: other.size]
    )
    with pytest.raises(ValueError, match="blind"):
        estimators.estimate("calibrated", {"a1": sim.observed["a1"]}, sim.dt, sim.speed,
                            cfg.nominal_car, truth=sim.true_road, reference=ref)  # fmt: skip


@pytest.mark.parametrize("cond", ["phone_dashboard", "phone_floor"])
def test_calibrated_is_handed_the_nominal_geometry_not_the_samples(cond):
    """Each sample's half-car has its own geometry (phone, holder, axle split, tyres, wheel
    masses) within the ranges of halfcars.GEOMETRY; what ``calibrated`` is handed is the
    condition's nominal car, which differs from every sample's true car in each of them."""
    cfg = config.load([])
    rjob = jobs.ResponsesJob.of(settings.responses_settings(cfg, "C", cond, "mkc", 60, 54, 0))
    nominal = halfcars.half_car(rjob.car)
    n = 20
    cars = halfcars.sample_half_cars(rjob, np.arange(n))
    ref = reference_inputs.references(rjob, {}, 9.5, np.arange(n))
    handed = [estimators.calibrated._half_nominal(ref, i) for i in range(n)]
    assert all(h == nominal for h in handed)  # the condition's nominal, every field
    rigid = nominal.holder_hz is None
    fields = [f for f in halfcars.GEOMETRY_FIELDS if not (rigid and f.startswith("holder_hz"))]
    for car, h in zip(cars, handed):
        for f in fields:
            assert getattr(car, f) != getattr(h, f), (cond, f)
        assert car.wheelbase == pytest.approx(nominal.wheelbase, rel=1e-12)  # measured by hand
        assert abs(car.x_phone - nominal.x_phone) <= halfcars.GEOMETRY["x_phone"]
        assert abs(car.a / car.wheelbase - nominal.a / nominal.wheelbase) <= 0.05 + 1e-12
        for side in ("front", "rear"):
            kt = getattr(car, f"k_tyre_{side}") / getattr(nominal, f"k_tyre_{side}")
            mw = getattr(car, f"m_wheel_{side}") / getattr(nominal, f"m_wheel_{side}")
            assert abs(kt - 1) <= 0.15 and abs(mw - 1) <= 0.2
            assert 0.0 <= getattr(car, f"c_tyre_{side}") <= 500.0
        assert (car.holder_hz is None) == rigid
        if not rigid:
            assert abs(car.holder_hz / nominal.holder_hz - 1) <= 0.3
    # spread over the samples, not one offset: the phone's position spans most of its range
    assert np.ptp([c.x_phone for c in cars]) > 0.8 * 2 * halfcars.GEOMETRY["x_phone"]
    # the variation's draws are the quarter-car cells' own (the geometry has its own stream)
    draws = seeds.standard_draws(cfg.seed, np.arange(n), "uniform")
    f, _ = seeds.variation_factors(draws, "mkc", 60.0, "uniform")
    np.testing.assert_allclose([c.m_body for c in cars], nominal.m_body * f["m1"], rtol=1e-12)
