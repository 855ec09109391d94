"""A stated sprung mass (``adaptive``'s ``car_prior={"m1": u}``) and the fallback on a bound.

References are independent of the estimator: the true road, the true car drawn per sample,
and the ORACLE multichannel Wiener filter given the true car and noise
(:func:`roadest.estimators.wiener.oracle_bound`); finite differences for the prior's
derivatives. Roads are Gaussian with a piecewise power-law spectrum, simulated by roadest's
own linear quarter car (the bench of experiments/mass_prior.py measures the same on an
independent simulation).
"""

import numpy as np
import pytest

from roadest import estimators, iso8608, metrics, noise, vehicle
from roadest.cli import estimate as cli_estimate
from roadest.estimators import _adaptive_ident as ident
from roadest.estimators import wiener

DT, SPEED, DX, MARGIN, SNR = 1e-3, 15.0, 0.05, 20.0, 9.5
NOMINAL = vehicle.PAPER_CAR
N = 12
STATED = {"m1": 0.10}


def _road(slopes, breaks, n, rng, length=140.0, gd=256e-6):
    """Gaussian roads of a continuous piecewise power-law PSD (waviness ``slopes`` between
    ``breaks``, cycles/m; class C's level at 0.1 cycles/m), on the time grid at SPEED."""
    m = int(round(length / DX))
    nu = np.fft.rfftfreq(2 * m, DX)
    S = np.zeros_like(nu)
    k = nu > 0.011
    logs = np.log(gd) - slopes[0] * np.log(nu[k] / iso8608.N0)
    for j, nb in enumerate(breaks):
        logs -= (slopes[j + 1] - slopes[j]) * np.log(np.maximum(nu[k], nb) / nb)
    S[k] = np.exp(logs)
    c = rng.standard_normal((n, nu.size)) + 1j * rng.standard_normal((n, nu.size))
    prof = np.fft.irfft(c * np.sqrt(S / (2 * m * DX) / 2) * 2 * m, n=2 * m, axis=-1)[:, :m]
    return vehicle.road_to_time(iso8608.taper(prof, DX, 5.0), DX, SPEED, DT)


def _case(slopes, breaks, seed, m1_var=0.10, kc_var=0.60):
    """Road, recording, true car and the ORACLE's road (true car and noise PSDs, class C's
    level with the road's waviness if it has one slope, else 2)."""
    rng = np.random.default_rng(seed)
    road = _road(slopes, breaks, N, rng)
    u = rng.uniform(-1.0, 1.0, (3, N))
    car = NOMINAL.replace(
        m1=NOMINAL.m1 * (1 + m1_var * u[0]),
        k1=NOMINAL.k1 * (1 + kc_var * u[1]),
        c1=NOMINAL.c1 * (1 + kc_var * u[2]),
        m2=np.full(N, NOMINAL.m2),
    )
    clean = vehicle.simulate(car, road, DT).sensors()
    obs = {s: noise.add_noise(clean[s], SNR, rng) for s in ("a1", "a2", "deflection")}
    psd = {s: 2 * DT * noise.noise_std(clean[s], SNR) ** 2 for s in obs}
    w = slopes[0] if len(slopes) == 1 else 2.0
    oracle = wiener.oracle_bound(obs, DT, SPEED, car, iso8608.GD_N0["C"], psd, waviness=w)
    return road, obs, car, oracle


def _err(road, est):
    return metrics.relative_error(road, est, DT, SPEED, margin_m=MARGIN)


SHAPES = {
    "iso": ((2.0,), ()),
    "bent": ((1.3, 5.6), (0.3,)),
    "two_slopes": ((3.0, 1.3), (0.15,)),
    "bends_twice": ((2.0, 4.0, 1.5), (0.25, 0.8)),
}


@pytest.fixture(scope="module")
def cases():
    out = {}
    for i, (name, (slopes, breaks)) in enumerate(SHAPES.items()):
        road, obs, car, oracle = _case(slopes, breaks, 40 + i)
        blind, info_blind = estimators.estimate_with_info("adaptive", obs, DT, SPEED, NOMINAL)
        est, info = estimators.estimate_with_info(
            "adaptive", obs, DT, SPEED, NOMINAL, car_prior=STATED
        )
        out[name] = dict(
            road=road, car=car, oracle=_err(road, oracle), blind=_err(road, blind),
            est=_err(road, est), info=info, info_blind=info_blind,
        )  # fmt: skip
    return out


def test_the_misfit_weight_is_one_on_iso_roads_and_below_where_the_road_bends(cases):
    """The bands' disagreement about m1 (``likelihood_weight``): full weight on the roads of
    the model, tempered on the roads that bend (measured: 11 of 12 at 1 on the ISO road;
    below 1 on 11 and 7 of 12 on the bent road and the road that bends twice)."""
    w = {k: c["info"]["likelihood_weight"] for k, c in cases.items()}
    print({k: np.round(v, 2).tolist() for k, v in w.items()})
    assert np.sum(w["iso"] == 1.0) >= 10
    assert np.sum(w["bent"] < 1.0) >= 9
    assert np.sum(w["bends_twice"] < 1.0) >= 5
    assert np.all((w["iso"] > 0) & (w["iso"] <= 1))
    np.testing.assert_array_equal(cases["iso"]["info_blind"]["likelihood_weight"], 1.0)


@pytest.mark.parametrize("shape", ["bent", "two_slopes", "bends_twice"])
def test_a_stated_mass_holds_where_the_road_departs_from_its_model(cases, shape):
    """k1 and c1 +-60 %, m1 within the stated 10 %: the road within 2 points of the ORACLE's
    mean and its worst sample within 3 times the ORACLE's worst; blind, the road's bend is
    taken for a car. A mass held as stated is the stated one. Measured (mean / max %, the
    ORACLE's beside): bent 3.96 / 6.82 (2.92 / 4.18), two slopes 4.21 / 5.11 (3.50 / 4.55),
    bends twice 4.08 / 11.18 (2.83 / 3.97); blind 14.6, 5.9, 21.3 % mean; m1 held as stated
    on 11, 12 and 10 of 12."""
    c = cases[shape]
    e, o, info = c["est"], c["oracle"], c["info"]
    print(shape, e.mean(), e.max(), o.mean(), o.max(), c["blind"].mean())
    assert e.mean() <= o.mean() + 2.0
    assert e.max() <= 3.0 * o.max()
    assert e.mean() < c["blind"].mean()
    held = info["m1_source"] == "stated"
    assert held.sum() >= 8
    np.testing.assert_allclose(info["m1"][held], NOMINAL.m1, rtol=1e-9)


def test_on_an_iso_road_a_true_statement_changes_little(cases):
    """The model's road: with a true statement the road is no worse than blind (within 0.3
    point) and within 2 points of the ORACLE (measured: 4.05 against 4.52 blind and the
    ORACLE's 3.34)."""
    c = cases["iso"]
    print(c["est"].mean(), c["blind"].mean(), c["oracle"].mean())
    assert c["est"].mean() <= c["blind"].mean() + 0.3
    assert c["est"].mean() <= c["oracle"].mean() + 2.0


def test_the_recording_outweighs_a_wrong_statement_on_an_iso_road():
    """An ISO road, the true m1 1.5 times the stated one (k1 and c1 nominal), 20 dB, runs of
    300 m (on 140 m the recording knows m1 about as well as a 10 % statement, and the
    statement is kept): the recording says otherwise on most runs, and m1 moves most of the
    way to the truth."""
    rng = np.random.default_rng(4)
    prof = iso8608.profile("C", 300.0, DX, rng, n_profiles=6)
    road = vehicle.road_to_time(iso8608.taper(prof, DX, 5.0), DX, SPEED, DT)
    true = NOMINAL.replace(m1=np.full(6, 1.5 * NOMINAL.m1), m2=np.full(6, NOMINAL.m2))
    clean = vehicle.simulate(true, road, DT).sensors()
    obs = {s: noise.add_noise(clean[s], 20.0, rng) for s in clean}
    _, info = estimators.estimate_with_info("adaptive", obs, DT, SPEED, NOMINAL, car_prior=STATED)
    print(
        info["m1"] / NOMINAL.m1,
        info["m1_source"],
        info["m1_conflict"],
        info["m1_information_ratio"],
    )
    assert np.sum(info["m1_source"] == "identified") >= 5
    assert np.median(info["m1"]) > 1.2 * NOMINAL.m1  # measured: 1.29 to 1.32 (the truth 1.5)


@pytest.mark.parametrize(("hold", "factor"), [("nominal", 1.0), ("bound", 1.2)])
def test_a_search_on_a_bound_holds_where_the_fallback_says(hold, factor):
    """The true m1 1.4 times the nominal and the m1 range 0.8 to 1.2: the search ends on the
    upper bound, and m1 is held at the nominal or on the bound, as ``fallback`` asks and
    ``held_at`` and ``m1_source`` say."""
    rng = np.random.default_rng(5)
    prof = iso8608.profile("C", 140.0, DX, rng, n_profiles=4)
    road = vehicle.road_to_time(iso8608.taper(prof, DX, 5.0), DX, SPEED, DT)
    true = NOMINAL.replace(m1=np.full(4, 1.4 * NOMINAL.m1), m2=np.full(4, NOMINAL.m2))
    clean = vehicle.simulate(true, road, DT).sensors()
    obs = {s: noise.add_noise(clean[s], 20.0, rng) for s in clean}
    _, info = estimators.estimate_with_info(
        "adaptive", obs, DT, SPEED, NOMINAL, ranges={"m1_over_nominal": (0.8, 1.2)},
        fallback=hold,
    )  # fmt: skip
    assert np.all(info["bound"] == "m1 high")
    np.testing.assert_allclose(info["m1"], factor * NOMINAL.m1, rtol=2e-3)
    assert np.all(info["held_at"] == hold) and np.all(info["m1_source"] == hold)
    assert np.all(info["fallback"] == "m1")


def test_bad_fallback_is_refused():
    obs = {"a1": np.random.default_rng(0).standard_normal((1, 4000))}
    with pytest.raises(ValueError, match="fallback must be one of"):
        estimators.estimate("adaptive", obs, DT, SPEED, NOMINAL, fallback="median")


def test_a_tightened_prior_has_the_derivatives_of_its_value():
    """Per-sample precision (a tempered likelihood): gradient and Hessian against central
    differences of the value."""
    prior = ident.CarPrior(np.log([372.0, 36540.0, 3300.0]), np.log1p([0.1, 1.0, 1.0]))
    tight = prior.tightened(np.array([1.0, 4.0, 25.0]))
    theta = np.log([[400.0, 90.0, 8.0], [300.0, 120.0, 10.0], [372.0, 98.0, 8.9]])
    h = 1e-5
    eye = np.eye(3)
    grad = np.stack(
        [(tight.value(theta + h * eye[i]) - tight.value(theta - h * eye[i])) / (2 * h) for i in range(3)], -1
    )  # fmt: skip
    np.testing.assert_allclose(tight.gradient(theta), grad, rtol=1e-6, atol=1e-6)
    hess = np.stack(
        [(tight.gradient(theta + h * eye[i]) - tight.gradient(theta - h * eye[i])) / (2 * h) for i in range(3)], -1
    )  # fmt: skip
    np.testing.assert_allclose(tight.hessian(), hess, rtol=1e-6, atol=1e-4)
    np.testing.assert_allclose(tight.take([0]).hessian()[0], prior.hessian(), rtol=1e-12)
    r = theta[:, 0] - np.log(372.0)
    extra = 0.5 * (np.array([1.0, 4.0, 25.0]) - 1.0) * r**2 / np.log1p(0.1) ** 2
    np.testing.assert_allclose(tight.value(theta) - prior.value(theta), extra, rtol=1e-12)


def test_the_command_says_what_it_held_and_what_it_identified():
    car = NOMINAL
    base = {"m1": np.array([380.0]), "likelihood_weight": np.array([0.25]),
            "m1_conflict": np.array([0.4]), "m1_information_ratio": np.array([0.3])}  # fmt: skip
    held = cli_estimate.mass_text({**base, "m1_source": np.array(["stated"], object)}, car, STATED)
    assert held.startswith("m1 held at the stated 372 kg +-10 %: 380 kg")
    assert "weighted 0.25" in held and "0.4 standard deviations" in held
    assert "0.3 times the statement's" in held
    ident_ = cli_estimate.mass_text(
        {**base, "m1_source": np.array(["identified"], object)}, car, STATED
    )
    assert ident_.startswith("m1 identified against the stated 372 kg +-10 %: 380 kg")
    assert cli_estimate.mass_text({**base, "m1_source": ["stated"]}, car, {}) is None
    assert cli_estimate.mass_text({**base, "m1_source": ["nominal"]}, car, STATED) is None


def test_the_bound_text_says_where_a_coordinate_was_held():
    """The command's line for a search that ended on a bound: the nominal value, or the
    bound's, as ``held_at`` says."""
    from roadest import drive

    info = {"at_bound": np.array([True]), "bound": np.array(["m1 low"], object),
            "fallback": np.array(["m1"], object), "held_at": np.array(["bound"], object),
            "m1": np.array([124.0]), "body_frequency_hz": np.array([1.4]),
            "damping_ratio": np.array([0.5])}  # fmt: skip
    assert drive.bound_text(info, NOMINAL) == (
        "search for m1 ended on its lower bound: m1 held on its bound, 124 kg"
    )
    info["held_at"] = np.array(["nominal"], object)
    assert drive.bound_text(info, NOMINAL).endswith("m1 held at the nominal 372 kg")


def test_roadest_estimate_says_what_it_did_with_a_stated_mass(tmp_path, capsys):
    """End to end: a car file with m1 and m1_uncertainty_pct, a three-sensor recording on the
    bent road (the nominal car): the command prints the stated mass and what it did."""
    import pandas as pd
    import yaml

    from roadest import cli

    rng = np.random.default_rng(8)
    road = _road((1.3, 5.6), (0.3,), 1, rng, length=150.0)
    cars = NOMINAL.replace(m1=np.full(1, NOMINAL.m1), m2=np.full(1, NOMINAL.m2))
    clean = vehicle.simulate(cars, road, DT).sensors()
    cols = {s: noise.add_noise(clean[s], 20.0, rng)[0] for s in ("a1", "a2", "deflection")}
    path = tmp_path / "drive.csv"
    pd.DataFrame({"time": np.arange(road.shape[1]) * DT, **cols}).to_csv(path, index=False)
    car = tmp_path / "car.yaml"
    fields = {k: float(getattr(NOMINAL, k)) for k in ("m1", "m2", "k1", "k2", "c1")}
    car.write_text(yaml.safe_dump({**fields, "m1_uncertainty_pct": 10}))
    status = cli.main(["estimate", str(path), "--speed", "15", "--car", str(car),
                       "--estimator", "adaptive"])  # fmt: skip
    out = capsys.readouterr()
    text = out.out + out.err
    assert status == 0, text
    assert "m1 held at the stated 372 kg +-10 %: 372 kg" in text


@pytest.mark.parametrize(
    ("cond", "samples", "measured"),
    [
        ("events", [283, 306], ((11.74, 23.14), (9.50, 13.05))),
        ("tyre_damping", [283], ((14.49,), (7.71,))),
    ],
)
def test_on_the_study_s_own_samples_the_bound_is_the_better_fallback(cond, samples, measured):
    """The default study's samples (its seeds and :func:`roadest.study.chain.simulate`) of the
    realism cells whose search ends on a bound (found by running all 500 of each cell,
    experiments/mass_prior.py fallback): held on the bound, each sample's error is lower than
    held at the nominal (``measured``: nominal, bound, %)."""
    from roadest import config
    from roadest.study import chain, design

    cfg = config.load([])
    sim = chain.simulate(cfg, design.Cell("C", "mkc", 60.0, 54.0, 9.5, cond), np.array(samples))
    obs = {k: v.astype(float) for k, v in sim.observed.items()}
    true = sim.true_road.astype(float)
    err = {}
    for hold in ("nominal", "bound"):
        est, info = estimators.estimate_with_info(
            "adaptive", obs, sim.dt, sim.speed, cfg.nominal_car, fallback=hold
        )
        assert np.all(info["at_bound"]) and np.all(info["held_at"] == hold)
        err[hold] = metrics.relative_error(true, est, sim.dt, sim.speed, margin_m=cfg.margin_m)
    print(cond, err)
    assert np.all(err["bound"] < err["nominal"])
    np.testing.assert_allclose(err["nominal"], measured[0], atol=0.05)
    np.testing.assert_allclose(err["bound"], measured[1], atol=0.05)
