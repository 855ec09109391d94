"""Measure what a stated sprung mass (``car_prior={"m1": u}``) does to ``adaptive``.

The independent bench of experiments/adaptive_study.py (its road synthesis and RK4 quarter
car, shared with no roadest simulator), 140 m at 15 m/s, 9.5 dB on a1, a2 and the
deflection, k1 and c1 each uniform within +-60 % of the nominal car's, and m1 either within
the stated uncertainty (``--m1-var``, default 10 %: the user's statement is true) or within
+-60 % (the statement is wrong). Roads (:data:`ROADS`): ISO 8608 of waviness 2 and 3.5, the
bent road of docs/adaptive.md (1.3 below 0.3 cycles/m, 5.6 above), a two-slope road that
flattens (3 below 0.15 cycles/m, 1.3 above), a road that bends twice (2 to 0.25 cycles/m,
4 to 0.8, 1.5 above) and the bench's SYNTHETIC measured-like road B. Per road and car: the ORACLE true-car filter
(:func:`roadest.estimators.wiener.oracle_bound`, given the true car and noise PSDs and
class C's level with the road's own waviness for the one-slope roads, w = 2 for the others),
``adaptive`` blind, with ``car_prior={"m1": u}`` as a prior only (:func:`prior_only`) and as
a stated mass, and the band-limited error's mean and max, m1's rms error and what
``info["m1_source"]`` says was done with the stated mass.

``fallback``: where a search that ends on a physical bound is better held, at the nominal
car's value or on the bound, on the default study's own samples of each realism condition
(:data:`STUDY_CONDITIONS`) and on the bench's bent roads with the car +-60 % off.

Usage::

    PYTHONPATH=scripts .venv/bin/python experiments/mass_prior.py --samples 12 --json out.json
    PYTHONPATH=scripts .venv/bin/python experiments/mass_prior.py fallback --samples 500 --seed 2024
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import importlib.util
import json
import sys
from pathlib import Path

import numpy as np

from roadest import estimators, iso8608, metrics, vehicle

ROOT = Path(__file__).resolve().parents[1]


@functools.cache
def _bench():
    """experiments/adaptive_study.py as a module (its independent simulator and oracle)."""
    spec = importlib.util.spec_from_file_location(
        "adaptive_study", ROOT / "experiments/adaptive_study.py"
    )
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # its dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


def broken_psd(slopes, breaks, gd=256e-6):
    """A PSD (m^3) of piecewise slopes ``slopes`` (waviness, from the longest waves) between
    ``breaks`` (cycles/m), continuous, level ``gd`` at n0 on the first piece's law extended,
    over the bench's band."""
    lo, hi = 0.011, 8.0
    slopes, breaks = list(slopes), list(breaks)

    def psd(n):
        n = np.asarray(n, dtype=float)
        logs = np.log(gd) - slopes[0] * np.log(n / iso8608.N0)
        for j, nb in enumerate(breaks):
            extra = -(slopes[j + 1] - slopes[j]) * np.log(np.maximum(n, nb) / nb)
            logs = logs + extra
        return np.where((n >= lo) & (n <= hi), np.exp(logs), 0.0)

    return psd


ROADS = {
    "ISO w = 2": ((2.0,), ()),
    "ISO w = 3.5": ((3.5,), ()),
    "bent (1.3 / 5.6 at 0.3 c/m)": ((1.3, 5.6), (0.3,)),
    "two slopes (3 / 1.3 at 0.15 c/m)": ((3.0, 1.3), (0.15,)),
    "bends twice (2 / 4 / 1.5 at 0.25, 0.8 c/m)": ((2.0, 4.0, 1.5), (0.25, 0.8)),
    "measured-like B": None,
}
"""Road shapes: (waviness per piece, breaks in cycles/m); None: the bench's SYNTHETIC
measured-like road B (segments of one and two slopes, joints and patches)."""


def recordings(road: str, n: int, seed: int, m1_var: float, kc_var: float = 0.6):
    """The bench's recordings on one road of :data:`ROADS`: truth, observed, dt, true cars,
    clean signals, the oracle's waviness."""
    b = _bench()
    shape = ROADS[road]
    rr, rc, rn = (np.random.default_rng(s) for s in np.random.SeedSequence([seed, 31]).spawn(3))
    h = b.DT / b.SUB
    dx = b.SIM_SPEED * h / 2
    n_out = int(np.floor(b.LENGTH_M / b.SIM_SPEED / b.DT)) + 1
    x = np.arange(2 * b.SUB * (n_out - 1) + 1) * dx
    if shape is None:
        prof = b._road_measured_like(n, x, dx, rr)
    else:
        prof = b._spectral(x.size, dx, broken_psd(*shape), rr, True, n)
    k = int(round(b.TAPER_M / dx))
    prof[:, :k] *= 0.5 * (1 - np.cos(np.pi * np.arange(k) / k))
    profd = np.gradient(prof, h / 2, axis=-1)
    u = rc.uniform(-1, 1, (3, n))
    nom = vehicle.PAPER_CAR
    var = {"m1": m1_var, "k1": kc_var, "c1": kc_var}
    car = {f: getattr(nom, f) * (1 + var[f] * u[i]) for i, f in enumerate(("m1", "k1", "c1"))}
    car.update(m2=np.full(n, nom.m2), k2=np.full(n, nom.k2), c2=np.zeros(n))
    car.update(ratio=np.ones(n), liftoff=False)
    clean, _ = b._simulate(car, prof, profd, h)
    obs = {s: b._noise(clean[s], 9.5, rn) for s in b.ALL}
    w = shape[0][0] if shape is not None and len(shape[0]) == 1 else 2.0
    return prof[:, :: 2 * b.SUB], obs, b.DT, car, clean, w


@contextlib.contextmanager
def prior_only():
    """Within the block a stated mass is only a Gaussian prior added to the likelihood (no
    misfit weight, no decision): ``adaptive``'s stated-mass step is patched out for the run
    (with ``fallback="nominal"`` this is the estimator of the commit before the step)."""
    from roadest.estimators import adaptive

    saved = adaptive._Identification._hold_stated
    adaptive._Identification._hold_stated = lambda self, like, *a: like
    try:
        yield
    finally:
        adaptive._Identification._hold_stated = saved


def _rms_pct(ratio) -> float:
    return float(100 * np.sqrt(np.mean((np.asarray(ratio) - 1.0) ** 2)))


def run(roads, n: int, seed: int, m1_vars, u: float) -> list[dict]:
    """Per road and m1 variation: the oracle, ``adaptive`` blind, with the stated m1 as a
    prior only (:func:`prior_only`) and with the stated mass held unless contradicted."""
    b = _bench()
    nom = vehicle.PAPER_CAR
    out = []
    for road in roads:
        for m1_var in m1_vars:
            truth, obs, dt, car, clean, w = recordings(road, n, seed, m1_var)
            v = b.SIM_SPEED

            def score(x, truth=truth, dt=dt, v=v):
                e = metrics.relative_error(truth, x, dt, v, margin_m=b.MARGIN_M)
                return e

            true_car = nom.replace(
                m1=car["m1"], k1=car["k1"], c1=car["c1"], m2=car["m2"], k2=car["k2"]
            )
            e_or = score(b.oracle(obs, clean, 9.5, dt, v, true_car, gd_n0=b.GD_C, waviness=w))
            rec = {"road": road, "m1 var %": 100 * m1_var, "samples": n}
            rec["oracle mean / max %"] = (float(e_or.mean()), float(e_or.max()))
            stated = {"car_prior": {"m1": u}}
            for label, opts, ctx in (
                ("blind", {}, contextlib.nullcontext),
                ("prior only", {**stated, "fallback": "nominal"}, prior_only),
                (f"m1 {100 * u:g} %", stated, contextlib.nullcontext),
            ):
                with ctx():
                    est, info = estimators.estimate_with_info("adaptive", obs, dt, v, nom, **opts)
                e = score(est)
                rec[f"{label} mean / max %"] = (float(e.mean()), float(e.max()))
                rec[f"{label} m1 rms %"] = _rms_pct(info["m1"] / car["m1"])
                rec[f"{label} m1 off stated rms %"] = _rms_pct(info["m1"] / nom.m1)
                if "m1_source" in info:
                    src, cnt = np.unique(info["m1_source"], return_counts=True)
                    rec[f"{label} m1 source"] = {str(s): int(c) for s, c in zip(src, cnt)}
                if "likelihood_weight" in info:
                    rec[f"{label} median likelihood weight"] = float(
                        np.median(info["likelihood_weight"])
                    )
                rec[f"{label} at bound"] = int(np.sum(info["at_bound"]))
            out.append(rec)
            print(json.dumps(rec), flush=True)
    return out


STUDY_CONDITIONS = (
    "paper", "iso_w1.5", "iso_w2.5", "iso_w3", "events", "tyre_damping", "damper_1to3",
    "logger_100hz",
)  # fmt: skip
"""The realism conditions of config/config.yaml the fallback is measured on (the phone
conditions are a1-only half-cars: there the whole nominal car is held, as before)."""


def _fallback_row(label, truth, obs, dt, v, car_m1, n, margin):
    """``adaptive`` (default prior) with each fallback on one set of recordings."""
    nom = vehicle.PAPER_CAR
    rec = {"condition": label, "samples": n}
    errs = {}
    for hold in ("nominal", "bound"):
        est, info = estimators.estimate_with_info("adaptive", obs, dt, v, nom, fallback=hold)
        e = metrics.relative_error(truth, est, dt, v, margin_m=margin)
        errs[hold] = e
        rec[f"{hold} mean / max %"] = (float(e.mean()), float(e.max()))
        rec[f"{hold} flagged"] = int(np.sum(info["flag"]))
        at = info["at_bound"]
        rec["at bound"] = int(at.sum())
        rec["bounds"] = sorted({str(x) for x in info["bound"][at]})
        rec[f"{hold} m1 rms %"] = _rms_pct(info["m1"] / car_m1)
    at = errs["nominal"] != errs["bound"]
    if at.any():
        rec["samples that differ"] = int(at.sum())
        for hold in ("nominal", "bound"):
            e = errs[hold][at]
            rec[f"{hold} on them mean / max %"] = (float(e.mean()), float(e.max()))
    print(json.dumps(rec), flush=True)
    return rec


def run_fallback(n: int, seed: int, conditions=STUDY_CONDITIONS) -> list[dict]:
    """The fallback held at the nominal car's value against held on the bound, on the
    study's own samples (roadest's simulation, :func:`adaptive_study.recordings`: class C,
    +-60 %, 54 km/h, 9.5 dB, three sensors) of each condition, and on the bench's bent road
    with the car +-60 % off."""
    b = _bench()
    out = []
    for cond in conditions:
        road, car, obs, speed, dt, _ = b.recordings(b.Cell("goal"), n, seed, cond)
        m1 = np.asarray(car.m1, dtype=float)
        out.append(_fallback_row(cond, road, obs, dt, speed, m1, n, b.MARGIN_M))
    for name in ("bent (1.3 / 5.6 at 0.3 c/m)", "bends twice (2 / 4 / 1.5 at 0.25, 0.8 c/m)"):
        truth, obs, dt, car, _, _ = recordings(name, n, seed, 0.6)
        out.append(
            _fallback_row(
                f"bench {name}, +-60 %", truth, obs, dt, b.SIM_SPEED, car["m1"], n, b.MARGIN_M
            )
        )
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", nargs="?", default="table", choices=("table", "fallback"))
    ap.add_argument("--samples", type=int, default=12)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--prior", type=float, default=0.10, help="stated m1 uncertainty, fraction")
    ap.add_argument("--m1-var", type=float, nargs="+", default=[0.10, 0.60])
    ap.add_argument("--roads", nargs="+", default=list(ROADS), choices=list(ROADS))
    ap.add_argument("--json", type=Path, default=None, help="write the rows here")
    a = ap.parse_args()
    if a.what == "fallback":
        rows = run_fallback(a.samples, a.seed)
    else:
        rows = run(a.roads, a.samples, a.seed, a.m1_var, a.prior)
    if a.json:
        a.json.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
