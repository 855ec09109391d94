"""Measure what ``adaptive`` identifies where the road or the recording misleads it.

Three measurements (docs/adaptive.md, "Physical ranges and the car's prior"):

``real DIR``
    Real phone recordings (phyphox exports: ``Accelerometer.csv`` with "Time (s)", "Z
    (m/s^2)", and ``Location.csv`` with "Velocity (m/s)", -1 meaning no value), a1 = Z minus
    its mean on a uniform grid; each run cut into 30 s windows driven above 5 m/s throughout,
    each window estimated at its median GPS speed with a1 only. Per window: the identified
    m1, k1, c1, body frequency and damping ratio, whether the search ended on a bound and
    the fallback taken, and the IRI of ``adaptive``'s and ``wiener``'s estimates. This reader
    is for measuring only (the project's reader is ``roadest.recording``).
``bent``
    An independent simulation (experiments/adaptive_study.py's road synthesis and RK4 quarter car)
    of a road whose spectrum bends: ISO class C level, waviness 1.3 below 0.3 cycles/m and
    5.6 above (no measured profile is shipped; this mimics the one described in
    docs/adaptive.md), 140 m at 15 m/s, 9.5 dB on a1, a2 and the deflection; the nominal car
    and the car +-60 % off on m1, k1, c1; ``adaptive`` with its default prior and with a
    user's prior, ``wiener``, and the ORACLE true-vehicle filter
    (:func:`roadest.estimators.wiener.oracle_bound` given the true car and noise and class
    C's level with w = 2: the road's bend is not given).
``bent-priors``
    The same bent road's first samples with the third road-prior family (``convex``)
    replaced, as a measurement of what a better prior could buy: a log-log curvature of
    either sign; two slopes with the break at this road's own bend (an ORACLE on the road's
    shape); two slopes with the break chosen per sample by the likelihood among
    ``BREAKS_C_PER_M``. The replacement is patched into ``_adaptive_model`` for the run only.
``twin``
    The bent road's recordings and, for each, twin roads that a car with m1, k1 and c1
    ``TWIN_KAPPAS`` times the true car's (the same body frequency and damping ratio) must
    drive to record the same signals (:func:`twin_road`, closed form; checked by simulating
    the twin with the bench's RK4); the least error any one estimate can have on both roads
    of a pair (:func:`pair_bound`), and ``adaptive``'s and ``wiener``'s errors on each; and,
    for the nominal car in closed form, each twin's distance from the bent road and its
    spectrum's distance from one ISO slope and its ratio to the bent road's
    (:func:`twin_shapes`), and how a second drive at another speed tells the twins apart
    (:func:`second_speed`).
``paper``
    The paper's cell (class C, m1, k1, c1 +-60 %, 54 km/h, 9.5 dB, a1 + a2 + deflection), by
    experiments/adaptive_study.py's ``recordings`` (the study's own samples,
    :func:`roadest.study.simulate`): mean and max band-limited error.

Usage::

    PYTHONPATH=scripts .venv/bin/python experiments/real_identification.py real PATH/phyphox-gyor
    PYTHONPATH=scripts .venv/bin/python experiments/real_identification.py bent --samples 48
    PYTHONPATH=scripts .venv/bin/python experiments/real_identification.py bent-priors --samples 16
    PYTHONPATH=scripts .venv/bin/python experiments/real_identification.py twin --samples 48
    PYTHONPATH=scripts .venv/bin/python experiments/real_identification.py paper --samples 200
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

from roadest import estimators, iri, iso8608, metrics, vehicle

ROOT = Path(__file__).resolve().parents[1]
BREAKS_C_PER_M = np.geomspace(0.1, 1.0, 7)
"""Breaks of the two-slope prior the likelihood chooses among, cycles/m."""
WINDOW_S = 30.0
MIN_SPEED = 5.0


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


def read_phyphox(folder: Path) -> tuple[np.ndarray, float, np.ndarray]:
    """a1 (m/s^2, mean removed) on a uniform grid, its step (s) and the speed there (m/s, NaN
    where no GPS velocity is near)."""
    import pandas as pd

    acc = pd.read_csv(folder / "Accelerometer.csv")
    t, z = acc["Time (s)"].to_numpy(), acc["Z (m/s^2)"].to_numpy()
    keep = np.r_[True, np.diff(t) > 0]  # phyphox repeats a row's time now and then
    t, z = t[keep], z[keep]
    dt = float(np.median(np.diff(t)))
    grid = np.arange(t[0], t[-1], dt)
    a1 = np.interp(grid, t, z)
    loc = pd.read_csv(folder / "Location.csv")
    tl, v = loc["Time (s)"].to_numpy(), loc["Velocity (m/s)"].to_numpy()
    ok = v >= 0
    speed = np.interp(grid, tl[ok], v[ok], left=np.nan, right=np.nan)
    return a1 - a1.mean(), dt, speed


def windows(a1, dt, speed):
    """30 s windows whose speed stays above MIN_SPEED: (rows (k, n), median speeds)."""
    n = int(round(WINDOW_S / dt))
    rows, speeds = [], []
    for start in range(0, a1.size - n + 1, n):
        v = speed[start : start + n]
        if np.all(np.isfinite(v)) and v.min() > MIN_SPEED:
            rows.append(a1[start : start + n] - a1[start : start + n].mean())
            speeds.append(float(np.median(v)))
    return rows, speeds


def run_real(root: Path, options: dict) -> list[dict]:
    car = vehicle.PAPER_CAR
    out = []
    for folder in sorted(p for p in root.iterdir() if (p / "Accelerometer.csv").is_file()):
        a1, dt, speed = read_phyphox(folder)
        for i, (x, v) in enumerate(zip(*windows(a1, dt, speed))):
            obs = {"a1": x[None]}
            est, info = estimators.estimate_with_info("adaptive", obs, dt, v, car, **options)
            wie = estimators.estimate("wiener", obs, dt, v, car)
            dx = v * dt
            rec = {"run": folder.name, "window": i, "speed": v}
            for k in ("m1", "k1", "c1"):
                rec[k] = float(info[k][0])
            rec["f_body_hz"] = float(np.sqrt(rec["k1"] / rec["m1"]) / (2 * np.pi))
            rec["zeta"] = float(rec["c1"] / (2 * np.sqrt(rec["k1"] * rec["m1"])))
            for k in ("at_bound", "fallback", "bound"):
                if k in info:
                    v0 = info[k][0]
                    rec[k] = v0.item() if hasattr(v0, "item") else v0
            for name, r in (("adaptive", est[0]), ("wiener", wie[0])):
                rec[f"iri_{name}"] = float(iri.iri(r - r.mean(), dx))
            out.append(rec)
    return out


BENT_BREAK_C_PER_M = 0.3
"""Where the bent road's spectrum bends, cycles/m."""


def bent_psd(gd=256e-6, w_low=1.3, w_high=5.6, n_break=BENT_BREAK_C_PER_M):
    """Two-slope PSD (m^3) continuous at ``n_break``, level ``gd`` at n0, over the bench band."""
    lo, hi = 0.011, 8.0

    def psd(n):
        s = np.where(
            n < n_break,
            gd * (n / iso8608.N0) ** -w_low,
            gd * (n_break / iso8608.N0) ** -w_low * (n / n_break) ** -w_high,
        )
        return np.where((n >= lo) & (n <= hi), s, 0.0)

    return psd


def bent_recordings(n: int, seed: int, var: float, fine: bool = False):
    """The bench's recordings on the bent road: truth, observed, dt, true cars, clean
    signals; with ``fine`` also the road on the simulation's grid and its step (m)."""
    b = _bench()
    rr, rc, rn = (np.random.default_rng(s) for s in np.random.SeedSequence([seed, 41]).spawn(3))
    h = b.DT / b.SUB
    dx = b.SIM_SPEED * h / 2
    n_out = int(np.floor(b.LENGTH_M / b.SIM_SPEED / b.DT)) + 1
    x = np.arange(2 * b.SUB * (n_out - 1) + 1) * dx
    road = b._spectral(x.size, dx, bent_psd(), rr, True, n)
    k = int(round(b.TAPER_M / dx))
    road[:, :k] *= 0.5 * (1 - np.cos(np.pi * np.arange(k) / k))
    roadd = np.gradient(road, h / 2, axis=-1)
    u = rc.uniform(-1, 1, (3, n))
    nom = vehicle.PAPER_CAR
    car = {f: getattr(nom, f) * (1 + var * u[i]) for i, f in enumerate(("m1", "k1", "c1"))}
    car.update(m2=np.full(n, nom.m2), k2=np.full(n, nom.k2), c2=np.zeros(n))
    car.update(ratio=np.ones(n), liftoff=False)
    clean, _ = b._simulate(car, road, roadd, h)
    obs = {s: b._noise(clean[s], 9.5, rn) for s in b.ALL}
    out = road[:, :: 2 * b.SUB], obs, b.DT, car, clean
    return out + (road, dx) if fine else out


def _bent_cells(n: int, seed: int):
    """Per car variation (the nominal car, +-60 %): the variation and the bent road's
    recordings (:func:`bent_recordings`), with the speed and the per-sample error (%) of an
    estimate against the truth."""
    b = _bench()
    for var in (0.0, 0.6):
        truth, obs, dt, car, clean = bent_recordings(n, seed, var)

        def errors(x, truth=truth, dt=dt):
            return metrics.relative_error(truth, x, dt, b.SIM_SPEED, margin_m=b.MARGIN_M)

        yield var, obs, dt, b.SIM_SPEED, car, clean, errors


def _rms_log(ratio) -> float:
    return float(np.sqrt(np.mean(np.log(ratio) ** 2)))


def run_bent(n: int, seed: int, option_sets: dict) -> list[dict]:
    b = _bench()
    nom = vehicle.PAPER_CAR
    out = []
    for var, obs, dt, v, car, clean, errors in _bent_cells(n, seed):

        def score(x, errors=errors):
            e = errors(x)
            return float(e.mean()), float(e.max())

        w = score(estimators.estimate("wiener", obs, dt, v, nom))
        # ORACLE: the true car and noise, class C's level with w = 2 (the road bends)
        true_car = nom.replace(m1=car["m1"], k1=car["k1"], c1=car["c1"], m2=car["m2"], k2=car["k2"])
        bound = b.oracle(obs, clean, 9.5, dt, v, true_car)
        for label, opts in option_sets.items():
            est, info = estimators.estimate_with_info("adaptive", obs, dt, v, nom, **opts)
            rec = {"var %": 100 * var, "adaptive options": label}
            rec["adaptive mean / max %"] = score(est)
            rec["wiener mean / max %"] = w
            rec["oracle true car mean / max %"] = score(bound)
            rec["m1 / true median"] = float(np.median(info["m1"] / car["m1"]))
            rec["m1 rms log"] = _rms_log(info["m1"] / car["m1"])
            if "at_bound" in info:
                rec["at bound"] = int(np.sum(info["at_bound"]))
            out.append(rec)
    return out


TWIN_KAPPAS = (0.6, 1.25)
"""m1, k1 and c1 of the twin cars as multiples of the true car's (their body frequency and
damping ratio are the true car's)."""


def quarter_car_denominator(s, m1, k1, c1, m2, k2, c2):
    """The quarter car's characteristic polynomial divided by m1, at the Laplace variable s.

    With ``p = k1 / m1``, ``q = c1 / m1``, the body ``B = s^2 + q s + p`` and the tyre side
    ``W = m2 s^2 + c2 s + k2``, the determinant of the two equations of motion divided by m1
    is ``B W + m1 s^2 (q s + p)``. Every sensor's response to the road is a numerator in
    ``p``, ``q``, ``k2``, ``c2`` over it (X1 / R = (q s + p)(c2 s + k2) / den, X2 / R =
    B (c2 s + k2) / den), so two cars with the same ``p`` and ``q`` differ only by it.
    """
    p, q = k1 / m1, c1 / m1
    return (s**2 + q * s + p) * (m2 * s**2 + c2 * s + k2) + m1 * s**2 * (q * s + p)


def scaled(car: dict, kappa: float) -> dict:
    """``car`` (a dict of per-sample values) with m1, k1 and c1 times ``kappa``."""
    return {**car, **{k: np.asarray(car[k]) * kappa for k in ("m1", "k1", "c1")}}


def body_response(s, m1, k1, c1, m2, k2, c2):
    """The quarter car's body displacement per unit road, ``X1 / R = (q s + p)(c2 s + k2) /
    den`` (:func:`quarter_car_denominator`); a1's is ``s^2`` times it."""
    p, q = k1 / m1, c1 / m1
    return (q * s + p) * (c2 * s + k2) / quarter_car_denominator(s, m1, k1, c1, m2, k2, c2)


def twin_road(road: np.ndarray, dx: float, speed: float, car: dict, twin: dict) -> np.ndarray:
    """The road that ``twin`` must drive at ``speed`` for its body to move as ``car``'s does
    on ``road`` (m, ``(samples, n)`` on a grid of ``dx`` m; cars as dicts of per-sample m1,
    k1, c1, m2, k2, c2): ``R' = R X1(car) / X1(twin)`` (:func:`body_response`), applied by FFT
    with the road padded to twice its length. a1 is then the same; when the two cars share
    ``k1 / m1`` and ``c1 / m1`` (:func:`scaled`) the ratio is ``den(twin) / den(car)`` and
    every sensor's signal is the same."""
    n = road.shape[-1]
    size = 2 * n
    s = 2j * np.pi * np.fft.rfftfreq(size, dx) * speed
    keys = ("m1", "k1", "c1", "m2", "k2", "c2")
    ratio = body_response(s, *(np.asarray(car[k], dtype=float)[:, None] for k in keys))
    ratio = ratio / body_response(s, *(np.asarray(twin[k], dtype=float)[:, None] for k in keys))
    return np.fft.irfft(np.fft.rfft(road, size, axis=-1) * ratio, size, axis=-1)[:, :n]


def pair_bound(a: np.ndarray, b: np.ndarray, dt: float, speed: float) -> np.ndarray:
    """The least error any single estimate can have on both of two roads, percent.

    For the metric's band-passed, windowed roads ``A`` and ``B`` and any estimate ``E``,
    ``e_A |A| + e_B |B| >= 100 |A - B|`` (the triangle inequality), so the mean of the two
    errors weighted by ``|A|`` and ``|B|``, and hence the larger, is at least
    ``100 |A - B| / (|A| + |B|)``, which is returned per sample.
    """
    bench = _bench()
    w = metrics.central_window(a.shape[-1], dt, speed, bench.MARGIN_M)
    ba, bb = (metrics.bandpass(x, dt, speed)[..., w] for x in (a, b))
    norm = np.linalg.norm
    return 100 * norm(ba - bb, axis=-1) / (norm(ba, axis=-1) + norm(bb, axis=-1))


def _nominal_den_ratio(s, kappa: float):
    """``den(twin) / den(nominal)`` at the Laplace variable s for the nominal car's twin of
    ``kappa`` (:func:`quarter_car_denominator`)."""
    car = vehicle.PAPER_CAR

    def den(k):
        return quarter_car_denominator(
            s, k * car.m1, k * car.k1, k * car.c1, car.m2, car.k2, car.c2
        )

    return den(kappa) / den(1.0)


def twin_shapes(kappas=(0.4, 0.5, 0.6, 0.8, 1.0, 1.25, 1.6, 2.0)) -> list[dict]:
    """For the nominal car on the bent road, in closed form over the metric's band: each
    twin's distance from the bent road (percent of its band-limited rms; the pair's bound is
    about half of it) and how far its spectrum lies from a single ISO slope (rms of the log
    PSD about the least-squares line in log-log; the bent road itself is ``kappa = 1``), and
    the least and largest ratio of its PSD to the bent road's."""
    v = _bench().SIM_SPEED
    n = np.geomspace(*metrics.DEFAULT_BAND, 2000)
    s = 2j * np.pi * n * v
    psd, dn = bent_psd()(n), np.gradient(n)
    line = np.stack([np.ones_like(n), np.log(n)], axis=-1)
    out = []
    for kappa in kappas:
        ratio = _nominal_den_ratio(s, kappa)
        log_psd = np.log(psd * np.abs(ratio) ** 2)
        resid = log_psd - line @ np.linalg.lstsq(line, log_psd, rcond=None)[0]
        dist = np.sqrt(np.sum(psd * np.abs(1 - ratio) ** 2 * dn) / np.sum(psd * dn))
        out.append(
            {
                "kappa": kappa,
                "distance from the bent road %": float(100 * dist),
                "rms log PSD about one slope": float(np.sqrt(np.mean(resid**2))),
                "PSD / the bent road's, min and max": (
                    float(np.min(np.abs(ratio) ** 2)),
                    float(np.max(np.abs(ratio) ** 2)),
                ),
            }
        )
    return out


def second_speed(speeds=(10.0, 20.0)) -> list[dict]:
    """What a second drive over the same road tells the twins apart by, in closed form for the
    nominal car: the twin (:data:`TWIN_KAPPAS`) of a drive at the bench's speed, driven again
    at another speed, records a PSD ``|den(f) / den'(f)|^2 |den'(f v1/v) / den(f v1/v)|^2``
    times the true car's (``den`` the true car's, ``den'`` the twin's; 1 at the first
    speed). Per speed and twin: its range in dB over 0.5 to 20 Hz, and the Whittle
    likelihood's expected log ratio per frequency bin there, ``mean(r - 1 - ln r)``."""
    v1 = _bench().SIM_SPEED
    s = 2j * np.pi * np.linspace(0.5, 20.0, 2000)
    out = []
    for v in speeds:
        for kappa in TWIN_KAPPAS:
            r = np.abs(_nominal_den_ratio(s * v1 / v, kappa) / _nominal_den_ratio(s, kappa)) ** 2
            db = 10 * np.log10(r)
            out.append(
                {
                    "second speed m/s": v,
                    "twin kappa": kappa,
                    "dB min / max": (float(db.min()), float(db.max())),
                    "log ratio per bin": float(np.mean(r - 1 - np.log(r))),
                }
            )
    return out


def run_twin(n: int, seed: int) -> list[dict]:
    """The bent road's recordings and their twins: per car variation and twin, whether the
    twin's recording is the same (largest relative difference of the clean signals), the
    pair's bound (:func:`pair_bound`) over the samples whose twin car lies within the
    physical ranges (``roadest.vehicle.PHYSICAL_RANGES``), and ``adaptive``'s and
    ``wiener``'s errors against the bent road and the twin road (one estimate each, since
    the recording is one)."""
    b = _bench()
    nom = vehicle.PAPER_CAR
    h = b.DT / b.SUB
    out = []
    for var in (0.0, 0.6):
        truth, obs, dt, car, clean, road, dx = bent_recordings(n, seed, var, fine=True)
        v = b.SIM_SPEED
        est = {
            "adaptive": estimators.estimate("adaptive", obs, dt, v, nom),
            "wiener (nominal car)": estimators.estimate("wiener", obs, dt, v, nom),
        }
        twins, physical = {}, {}
        for kappa in TWIN_KAPPAS:
            twin_car = scaled(car, kappa)
            rt = twin_road(road, dx, v, car, twin_car)
            clean_t, _ = b._simulate(twin_car, rt, np.gradient(rt, h / 2, axis=-1), h)
            twins[kappa] = rt[:, :: 2 * b.SUB]
            lo, hi = vehicle.PHYSICAL_RANGES["m1_over_nominal"]
            ok = (kappa * car["m1"] / nom.m1 >= lo) & (kappa * car["m1"] / nom.m1 <= hi)
            physical[kappa] = ok
            bound = pair_bound(truth, twins[kappa], dt, v)[ok]
            rec = {"var %": 100 * var, "twin kappa": kappa, "pairs": int(ok.sum())}
            rec["recording difference"] = max(
                float(
                    np.max(
                        np.linalg.norm(clean_t[k] - clean[k], axis=-1)
                        / np.linalg.norm(clean[k], axis=-1)
                    )
                )
                for k in b.ALL
            )
            rec["bound mean / max %"] = (float(bound.mean()), float(bound.max()))
            for name, x in est.items():
                e_bent = metrics.relative_error(truth, x, dt, v, margin_m=b.MARGIN_M)[ok]
                e_twin = metrics.relative_error(twins[kappa], x, dt, v, margin_m=b.MARGIN_M)[ok]
                rec[f"{name} bent / twin mean %"] = (float(e_bent.mean()), float(e_twin.mean()))
            out.append(rec)
        k0, k1 = TWIN_KAPPAS
        ok = physical[k0] & physical[k1]
        both = pair_bound(twins[k0], twins[k1], dt, v)[ok]
        out.append(
            {
                "var %": 100 * var,
                "twins": TWIN_KAPPAS,
                "pairs": int(ok.sum()),
                "bound mean / max %": (float(both.mean()), float(both.max())),
            }
        )
    return out


@contextlib.contextmanager
def third_family(curvature=None, break_c_per_m=None):
    """Within the block, ``adaptive``'s ``convex`` prior family is replaced: with
    ``curvature=(low, high)`` the curvature's range; with ``break_c_per_m`` the family
    becomes two slopes, ``log Gd = a - w L - d max(L - Lb, 0)``, ``d`` free within +-6."""
    from roadest.estimators import _adaptive_model as m

    saved = m.design, m.CURVATURE_RANGE
    if curvature is not None:
        m.CURVATURE_RANGE = tuple(curvature)
    if break_c_per_m is not None:
        lb = float(np.log(break_c_per_m / iso8608.N0))

        def design(L, kind, speed):
            if kind != "convex":
                return saved[0](L, kind, speed)
            L = np.asarray(L, dtype=float)
            cols = [np.ones_like(L), -L, -np.maximum(L - lb, 0.0)]
            return np.stack(cols, axis=-1), np.full_like(L, -np.log(speed))

        m.design, m.CURVATURE_RANGE = design, (-6.0, 6.0)
    try:
        yield
    finally:
        m.design, m.CURVATURE_RANGE = saved


def run_bent_priors(n: int, seed: int) -> list[dict]:
    nom = vehicle.PAPER_CAR
    out = []
    for var, obs, dt, v, car, _, errors in _bent_cells(n, seed):

        def run(obs=obs, dt=dt, v=v, car=car, errors=errors, **kw):
            with third_family(**kw):
                est, info = estimators.estimate_with_info("adaptive", obs, dt, v, nom)
            return errors(est), info["neg_log_likelihood"], info["m1"] / car["m1"]

        def row(label, err, ratio, var=var):
            rec = {
                "var %": 100 * var,
                "third family": label,
                "mean / max %": (err.mean(), err.max()),
            }
            out.append({**rec, "m1 rms log": _rms_log(ratio)})

        row("convex (the default)", *run()[::2])
        row("curvature -1 to 1", *run(curvature=(-1.0, 1.0))[::2])
        # ORACLE: the break where this road bends
        row(
            f"ORACLE two slopes, break {BENT_BREAK_C_PER_M:g} c/m",
            *run(break_c_per_m=BENT_BREAK_C_PER_M)[::2],
        )
        runs = [run(break_c_per_m=nb) for nb in BREAKS_C_PER_M]
        pick = np.argmin([r[1] for r in runs], axis=0)
        cols = np.arange(pick.size)
        err = np.array([r[0] for r in runs])[pick, cols]
        row("two slopes, break by likelihood", err, np.array([r[2] for r in runs])[pick, cols])
        out[-1]["breaks picked"] = [float(round(BREAKS_C_PER_M[k], 2)) for k in pick]
    return out


def run_paper(n: int, seed: int, options: dict) -> dict:
    b = _bench()
    road, car, obs, speed, dt, _ = b.recordings(b.Cell("goal"), n, seed)
    est, info = estimators.estimate_with_info(
        "adaptive", obs, dt, speed, vehicle.PAPER_CAR, **options
    )
    e = metrics.relative_error(road, est, dt, speed, margin_m=b.MARGIN_M)
    rec = {
        "samples": n,
        "mean %": float(e.mean()),
        "se of mean %": float(e.std(ddof=1) / np.sqrt(n)),
        "max %": float(e.max()),
        "m1 rms %": float(100 * np.sqrt(np.mean((info["m1"] / car.m1 - 1) ** 2))),
    }
    if "at_bound" in info:
        rec["at bound"] = int(np.sum(info["at_bound"]))
    return rec


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=("real", "bent", "bent-priors", "twin", "paper"))
    ap.add_argument("folder", nargs="?", type=Path)
    ap.add_argument("--samples", type=int, default=48)
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--options", default="{}", help="adaptive options, JSON")
    ap.add_argument("--user-prior", default=None, help="bent: also a car_prior, JSON")
    a = ap.parse_args()
    options = json.loads(a.options)
    if a.what == "real":
        rows = run_real(a.folder, options)
    elif a.what == "bent":
        sets = {"default": options}
        if a.user_prior:
            sets["car_prior " + a.user_prior] = {**options, "car_prior": json.loads(a.user_prior)}
        rows = run_bent(a.samples, a.seed, sets)
    elif a.what == "bent-priors":
        rows = run_bent_priors(a.samples, a.seed)
    elif a.what == "twin":
        rows = twin_shapes() + second_speed() + run_twin(a.samples, a.seed)
    else:
        rows = [run_paper(a.samples, a.seed, options)]
    for r in rows:
        print(json.dumps(r))


if __name__ == "__main__":
    main()
