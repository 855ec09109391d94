"""Real phone drives through the ``roadest`` command with its default estimator.

The drives are the cut phyphox exports of ``tests/data/phyphox-gyor`` (an iPhone in a car
around Gyor, MIT; README there). No profile was measured on them, so the checks are what a
user expects of any drive, each against something outside the estimate: the same street
driven again (the second pass is a separate drive, matched to sections cut from the first
pass's own GPS track); the same export at half the rate (the rows averaged in pairs, as a
logger at 49.8 Hz would record it); the author's labels (q1 the best surface, q2 damaged);
the physical ranges of a car (``roadest.vehicle.PHYSICAL_RANGES``, from vehicle dynamics
texts). The helpers (finding the passes, cutting the sections and the exports, averaging
the rows) are experiments/real_drives.py's, which measures the same on the whole exports.

Targets the drives do not reach are ``xfail(strict=True, raises=AssertionError)`` with the
measured value (any other exception is an error, not the expected miss): they fail the suite
when they start to hold, so the README's numbers get updated.
"""

from pathlib import Path

import pytest

from conftest import experiment
from roadest import vehicle

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "phyphox-gyor"
pytestmark = pytest.mark.heavy  # the module's fixtures read and estimate whole drives


rd = experiment("real_drives")


@pytest.fixture(scope="module")
def default_reports():
    """``roadest estimate RUN.zip --json`` (the default estimator) of each copy."""
    return {run: rd.run_cli(["estimate", DATA / f"{run}.zip"]) for run in ("q1_00", "q2_01")}


@pytest.fixture(scope="module")
def street_folders(tmp_path_factory):
    """Where :func:`street` cuts each run's passes and writes their reports."""
    return {run: tmp_path_factory.mktemp(f"street_{run}") for run in ("q1_00", "q2_01")}


@pytest.fixture(scope="module")
def street(street_folders):
    """Both passes of q1_00 and q2_01 over the street each drives twice, per section."""
    return {run: rd.same_street(DATA / f"{run}.zip", w) for run, w in street_folders.items()}


def test_every_run_uses_the_phone_default(default_reports):
    for rep in default_reports.values():
        assert rep["estimator"] == "wiener"  # a1 alone: drive.DEFAULT_ESTIMATORS["a1"]
        assert rep["recording"]["rate_hz"] == pytest.approx(99.6, abs=0.1)


@pytest.mark.parametrize("run", ["q1_00", "q2_01"])
def test_same_street_both_passes_matched(street, run):
    s = street[run]
    (a0, a1), (b0, b1) = s["passes"]
    assert a1 < b0  # two passes, one after the other
    assert s["sections"] >= 8  # q1_00 8, q2_01 16 sections of 100 m
    # the first pass covers the sections cut from its own track, the return pass (the other
    # way: match_drive accepts a section's reverse direction) nearly all of them; each of
    # q2_01's passes stops once on the street, which leaves sections covered < 90 %
    for covered in s["covered"]:
        assert len(covered) >= s["sections"] - 3  # measured: q1_00 8 / 8, q2_01 13 / 15
    # the passes drive the street both ways: compare reports them apart, one pair a section
    assert s["compare"]["sections"] == []
    compared = s["compare"]["opposite"]
    assert {c["id"] for c in compared} == set(s["iri"][0])  # every section in both drives
    assert all(c["n"] == 1 for c in compared)


@pytest.mark.parametrize("run", ["q1_00", "q2_01"])
def test_same_street_iri_per_section_within_what_was_measured(street, run):
    # roadest compare's mean |IRI difference| per section, % of the mean: measured 24.1 %
    # (q1_00's copy) and 24.0 % (q2_01); on the whole q1_00 another street, 12.4 %
    # (experiments/real_drives.py). The passes run in opposite directions, so in
    # different lanes: on the copies the roughness at 5 m resolution does not correlate
    # between the passes at any shift up to 80 m (|r| < 0.22).
    assert street[run]["mad_pct"] <= 30.0


@pytest.mark.xfail(
    strict=True, raises=AssertionError, reason="measured 24.1 % (q1_00), 24.0 % (q2_01) per section"
)
@pytest.mark.parametrize("run", ["q1_00", "q2_01"])
def test_same_street_iri_per_section_target(street, run):
    assert street[run]["mad_pct"] <= 7.0


def test_the_two_passes_recordings_differ_as_their_iri_does(street, street_folders):
    """Why the same street is not within 7 %: on q2_01 the return pass drives the other way
    in the other lane, and the recording itself (the phone's vertical acceleration in the
    road's band, scaled to speed: experiments/real_repeat.py's ``proxy``) differs between
    the passes by about as much as the IRI (measured 24.5 % and 24.4 % per section), where
    the same wheel path driven back gives under 1 % (the simulated floor: 0.8 % proxy). The
    passes are :func:`street`'s, cut and estimated there."""
    import numpy as np

    rr = experiment("real_repeat")
    case = rr.repeat_case(DATA / "q2_01.zip", street_folders["q2_01"], street["q2_01"])
    headings = [np.median([case["per"][k][i]["heading"] for i in case["both"]]) for k in (0, 1)]
    assert abs(headings[0]) < 20.0 and abs(abs(headings[1]) - 180.0) < 20.0, headings
    proxy_pct = case["differ"]["proxy"][0]
    assert proxy_pct > 15.0, proxy_pct  # measured 24.5 %
    assert abs(proxy_pct - case["mad_pct"]) < 5.0, (proxy_pct, case["mad_pct"])
    floor = rr.proxy_floor(np.random.default_rng(20260), n_roads=2)
    assert floor["same"]["proxy"] < 3.0, floor  # measured 0.8 % on 6 roads


@pytest.fixture(scope="module")
def rate_reports(tmp_path_factory, default_reports):
    """Per copy: its folder, and the reports (``roadest estimate --json``) of the export, of
    the export averaged in pairs of rows at half the rate (rd.halved_csv) and at its own rate
    (rd.pair_mean_csv), each made once for the comparisons below."""
    out = {}
    for run in ("q1_00", "q2_01", "test_00"):
        e, work = DATA / f"{run}.zip", tmp_path_factory.mktemp(run)
        out[run] = {
            "work": work,
            "original": default_reports.get(run) or rd.run_cli(["estimate", e]),
            "half": rd.run_cli(["estimate", rd.halved_csv(e, work / f"{run}_half.csv")]),
            "paired": rd.run_cli(["estimate", rd.pair_mean_csv(e, work / f"{run}_pair.csv")]),
        }
    return out


@pytest.fixture(scope="module")
def halved(rate_reports):
    return {
        run: rd.rate_halved(DATA / f"{run}.zip", r["work"], r["original"], r["half"])
        for run, r in rate_reports.items()
    }


# mean |IRI(49.8 Hz) - IRI(99.6 Hz)| / IRI per 100 m segment, %: measured / tolerance
HALVED = {"q2_01": (0.9, 5.0), "test_00": (0.5, 5.0), "q1_00": (5.2, 7.0)}


@pytest.mark.parametrize("run", sorted(HALVED))
def test_rate_halved_iri_per_100_m(halved, run):
    h = halved[run]
    assert h["rates"][0] == pytest.approx(99.6, abs=0.1)
    assert h["rates"][1] == pytest.approx(49.8, abs=0.1)
    assert h["segments"] >= 8  # test_00 8, q1_00 30, q2_01 38 segments in both
    measured, tolerance = HALVED[run]
    # q2_01, test_00: the target (5 %); q1_00's copy, driven at 19 to 26 m/s for most of
    # it, a little above its measured value: the pair means themselves take 5.4 % off its
    # IRI per 100 m at the original rate (test_rate_alone_leaves_the_iri_as_it_is)
    assert h["mean_pct"] <= tolerance, f"measured {measured} % when written"


@pytest.mark.xfail(
    strict=True,
    raises=AssertionError,
    reason="measured 5.2 %: the pair means alone differ by 5.4 %",
)
def test_rate_halved_q1_00_target(halved):
    assert halved["q1_00"]["mean_pct"] <= 5.0


@pytest.mark.parametrize("run", ["q1_00", "q2_01", "test_00"])
def test_rate_alone_leaves_the_iri_as_it_is(rate_reports, run):
    # The two-sample means at 49.8 Hz against the same means at 99.6 Hz (one recording at
    # two rates): measured 0.7 % (q1_00), 0.2 % (q2_01), 0.1 % (test_00) mean per 100 m; the
    # pair means at 99.6 Hz against the export: 5.4 %, 0.9 %, 0.6 % (what is left of the
    # rate-halved difference lies in the recordings, not in the rate)
    e, r = DATA / f"{run}.zip", rate_reports[run]
    alone = rd.rate_alone(e, r["work"], r["paired"], r["half"])
    assert alone["mean_pct"] <= 2.0
    gain = rd.pair_gain(e, r["work"], r["original"], r["paired"])
    assert alone["mean_pct"] < gain["mean_pct"]


def test_good_route_smoother_than_damaged(default_reports):
    # the author's labels: q1 best quality surface, q2 significant damages; measured
    # 1.25 m/km against 3.02 m/km
    assert default_reports["q1_00"]["iri_m_per_km"] < default_reports["q2_01"]["iri_m_per_km"]


@pytest.fixture(scope="module")
def adaptive_stretches():
    return {
        run: rd.car_check(rd.run_cli(["estimate", DATA / f"{run}.zip", "--estimator", "adaptive"]))
        for run in ("q1_00", "q2_01", "test_00")
    }


def test_adaptive_car_within_physics_or_fallback(adaptive_stretches):
    car = vehicle.PAPER_CAR
    for run, stretches in adaptive_stretches.items():
        assert stretches, run
        for st in stretches:
            if st["at_bound"]:
                # a search on a bound is reported with its fallback, the nominal car
                assert st["bound"] and "m1" in st["fallback"], (run, st)
                assert st["m1"] == pytest.approx(car.m1, rel=1e-9)
            else:
                assert st["physical"], (run, st)
    # measured on the copies: 6 of 7 stretches on a bound, one car identified
    assert sum(not s["at_bound"] for v in adaptive_stretches.values() for s in v) >= 1


@pytest.mark.xfail(
    strict=True,
    raises=AssertionError,
    reason="measured spread 34 % (m1), 38 % (body frequency), 93 % (damping ratio)",
)
def test_adaptive_same_car_across_runs(adaptive_stretches):
    every = [s for v in adaptive_stretches.values() for s in v]
    for key in ("m1", "body_frequency_hz", "damping_ratio"):
        assert rd.spread_pct([s[key] for s in every]) <= 20.0, key


WHOLE = ROOT / "tests" / "data" / "phyphox-gyor-whole"
# docs/real-car.md, "The same drive at two rates", on the whole drives: mean / max % of
# |IRI(49.8 Hz) - IRI(99.6 Hz)| / IRI per 100 m segment, as measured (the quoted figures are
# these rounded; a re-run that moves one by more than its rounding fails here)
WHOLE_HALVED = {
    "q1_00": (3.2, 10.6),
    "q2_00": (0.7, 1.3),
    "q2_01": (0.9, 1.4),
    "q3_01": (0.6, 0.8),
    "test_00": (0.6, 1.5),
}


@pytest.mark.parametrize("run", sorted(WHOLE_HALVED))
def test_whole_drives_rate_halved_as_docs_quote(tmp_path, run):
    h = rd.rate_halved(WHOLE / f"{run}.zip", tmp_path)
    assert h["rates"][0] == pytest.approx(99.6, abs=0.1)
    assert h["rates"][1] == pytest.approx(49.8, abs=0.1)
    mean, worst = WHOLE_HALVED[run]
    assert h["mean_pct"] == pytest.approx(mean, abs=0.051), h
    assert h["max_pct"] == pytest.approx(worst, abs=0.051), h
