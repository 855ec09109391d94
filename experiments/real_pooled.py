"""Measure whether a1 windows driven at several speeds, pooled, identify the car.

The road's spectral features are fixed in wavenumber n (cycles/m), the car's in frequency f
(Hz). At one speed any car can be absorbed into the road's spectral shape; windows of one
drive at different speeds see the car at the same f and the road at different f, so a
likelihood pooled over them, with one road shape (in n) shared by every window, can tell the
car from the road. This script fits that likelihood and measures what it identifies.

The model of window k (speed v_k, Welch PSD I_k(f) of a1)::

    P_k(f) = |A1(f; m1, k1, c1)|^2 exp(level_k + shape(ln(f / v_k))) / v_k + noise_k

A1 is the quarter car's road-to-body-acceleration response (m2, k2 of the nominal car),
``shape`` a cubic B-spline in ln n shared by all windows with a second-difference penalty,
``level_k`` (window 0's fixed at 0) and a white floor ``noise_k`` per window. A Whittle
likelihood (each Welch bin weighted by its number of segments) over 0.5 to 20 Hz, minimised by
L-BFGS-B from a grid of cars, the car in ``(log m1, log f_body, log zeta)`` boxed by
:data:`roadest.vehicle.PHYSICAL_RANGES`.

``sim``
    experiments/adaptive_study.py's independent road synthesis and RK4 quarter car: the bent
    road of experiments/real_identification.py (ISO class C level, waviness 1.3 below 0.3
    cycles/m, 5.6 above) and an ISO w = 2 road; 30 s windows (after 3 s dropped) of one road
    shape, a new realisation per window (``mixed``: the windows alternate between the two
    shapes, which the model's one shape does not describe); 9.5 dB white noise on a1 at 1 kHz, then
    scipy.signal.decimate to 100 Hz. Cars: the nominal and four off by up to 40 % on m1, k1,
    c1. Per car and road: the pooled fit (two windows at each of 10, 15, 20 m/s) against the
    same likelihood with six windows at 15 m/s only.
``real DIR``
    The phyphox runs (experiments/real_identification.py's reader and 30 s windows above
    5 m/s), each run's windows pooled, then every run's together; the car, its flags, the
    window speeds, the spread of m1 across runs, and the fit's residual (rms over third-octave
    bands of ln(mean I / mean P)) with the same residual of the simulation for comparison.

Measured (8 repetitions per cell, smoothing 1, six 30 s windows; m1 rms relative error):

- bent road, five cars: pooled over 10, 15, 20 m/s 8 to 18 % (body frequency 3 to 8 %,
  damping ratio 4 to 11 %), one speed (15 m/s) 20 to 47 % (damping ratio 8 to 225 %); twelve
  windows, the nominal car: pooled 9 %, one speed 44 % at smoothing 0.1. Over 8, 14, 25 m/s:
  pooled 5 and 7 %, one speed (14 m/s) 39 and 41 % (the nominal and the 1.4 car).
- ISO w = 2 road: pooled 12 and 16 %, one speed 19 and 21 %.
- mixed (windows alternating between the two shapes): pooled m1 biased -22 % (rms 24 and
  26 %), the residual 0.42 to 0.48 against 0.20 to 0.24 where the shape is shared; with a
  tilt per window (``--tilt``) m1 rms 20 and 13 % (biases +15 and -9 %), body frequency 12 %.
- real runs: m1 on the upper bound (2 times nominal) in q1_00, q2_01, test_00 and all pooled,
  the damping ratio on its bound in q3_01; residual 0.26 to 0.61. With m1 held, -log L rises
  by 75 (q1_00), 28 (q2_01), 12 (test_00) from twice the nominal to the nominal: a pull, not a
  flat likelihood. A tyre twice as stiff (``--k2 2``) lowers -log L by 388 on q1_00 and frees
  m1 in four runs, but the cars disagree (m1 332 to 693 kg, body frequency 1.7 to 2.8 Hz).

Usage::

    PYTHONPATH=scripts .venv/bin/python experiments/real_pooled.py sim --reps 8
    PYTHONPATH=scripts .venv/bin/python experiments/real_pooled.py real PATH/phyphox-gyor
"""

from __future__ import annotations

import argparse
import functools
import importlib.util
import itertools
import json
import sys
from pathlib import Path

import numpy as np
from scipy import interpolate, optimize, signal

from roadest import vehicle

ROOT = Path(__file__).resolve().parents[1]
FIT_BAND_HZ = (0.5, 20.0)
NPERSEG_S = 5.12
"""Welch segment length, s (Hann, half overlap): 0.2 Hz bins, 10 segments in 30 s."""
KNOT_STEP = 0.4
"""Knot spacing of the road shape's cubic B-spline, in ln n (a factor 1.5 in n)."""
SMOOTH = 1.0
"""Weight of the squared second differences of the shape's coefficients (units of -log L).
On ``sim``'s bent road, pooled m1 rms error 8 to 18 % at 1 and 30, 11 to 37 % at 300 (a stiff
shape cannot bend with the road); at 0.1 the single-speed fit loses the car (m1 45 %)."""
STARTS = {"m1": (0.5, 1.0, 1.7), "f": (1.0, 1.5, 2.3), "zeta": (0.2, 0.45)}
"""Starting cars of the search: m1 / nominal, body frequency (Hz), damping ratio."""
BOUND_TOL = 1e-3
PROFILE_M1 = (0.5, 0.75, 1.0, 1.5, 2.0)
SIM_SPEEDS = (10.0, 15.0, 20.0)
SIM_WINDOW_S = 30.0
SIM_DROP_S = 3.0
SIM_CARS = ((1.0, 1.0, 1.0), (1.4, 1.4, 1.4), (0.6, 0.6, 0.6), (1.3, 0.7, 1.2), (0.7, 1.3, 0.8))
"""True cars of ``sim``: (m1, k1, c1) / nominal. The second and third keep the nominal's body
frequency and damping ratio and change only m1 (against the fixed m2, k2)."""


@functools.cache
def _module(name: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / f"experiments/{name}.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # its dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


# ------------------------------------------------------------------------------------------
# The model
# ------------------------------------------------------------------------------------------
def body_response(f, m1, k1, c1, m2, k2):
    """Road displacement to body acceleration of the quarter car (no tyre damping), complex,
    1/s^2: ``s^2`` times experiments/real_identification.py's ``body_response`` (X1 / R) at
    ``s = 2 pi i f`` Hz."""
    s = 2j * np.pi * np.asarray(f, float)
    return s**2 * _module("real_identification").body_response(s, m1, k1, c1, m2, k2, 0.0)


def car_of(phys) -> dict:
    """(log m1, log f_body, log zeta) to m1, k1, c1 (SI) and the three physical numbers."""
    m1, fb, z = np.exp(phys)
    k1 = m1 * (2 * np.pi * fb) ** 2
    c1 = 2 * z * np.sqrt(k1 * m1)
    return {"m1": m1, "k1": k1, "c1": c1, "f_body_hz": fb, "zeta": z}


def car_bounds(nominal=vehicle.PAPER_CAR):
    """Bounds of (log m1, log f_body, log zeta): :data:`roadest.vehicle.PHYSICAL_RANGES`."""
    r = vehicle.PHYSICAL_RANGES
    lo = [np.log(nominal.m1 * r["m1_over_nominal"][0]), np.log(r["body_frequency_hz"][0]),
          np.log(r["damping_ratio"][0])]  # fmt: skip
    hi = [np.log(nominal.m1 * r["m1_over_nominal"][1]), np.log(r["body_frequency_hz"][1]),
          np.log(r["damping_ratio"][1])]  # fmt: skip
    return np.array(lo), np.array(hi)


def _ln_gain(phys, f, nominal=vehicle.PAPER_CAR):
    """ln |A1(f)|^2 of the car ``phys`` (log m1, log f_body, log zeta) on nominal's m2, k2."""
    c = car_of(phys)
    a = body_response(f, c["m1"], c["k1"], c["c1"], nominal.m2, nominal.k2)
    return np.log(np.abs(a) ** 2)


def welch_bins(x, dt, band=FIT_BAND_HZ):
    """Welch PSD (one-sided, (m/s^2)^2/Hz) in ``band`` (Hz): f, I, number of segments."""
    n = int(round(NPERSEG_S / dt))
    f, p = signal.welch(x, fs=1 / dt, nperseg=n, noverlap=n // 2, window="hann")
    keep = (f >= band[0]) & (f <= band[1])
    segs = 1 + (x.size - n) // (n - n // 2)
    return f[keep], p[keep], float(segs)


class Pooled:
    """The pooled likelihood of windows ``(f, I, nu, v)``: its parameters are the car (3),
    the shape's spline coefficients (J), levels of windows 1.. (K - 1), ln noise (K) and,
    with ``tilt``, a slope in ln n of windows 1.. (K - 1): each window's road then differs
    from the shared shape by a power law, not by a level only."""

    def __init__(self, bins, speeds, nominal=vehicle.PAPER_CAR, smooth=SMOOTH, tilt=False):
        self.nominal, self.smooth, self.tilt = nominal, smooth, tilt
        self.K = len(bins)
        self.f = np.concatenate([b[0] for b in bins])
        self.I = np.concatenate([b[1] for b in bins])
        self.nu = np.concatenate([np.full(b[0].size, b[2]) for b in bins])
        self.win = np.concatenate([np.full(b[0].size, k) for k, b in enumerate(bins)])
        self.v = np.asarray(speeds, float)
        u = np.log(self.f / self.v[self.win])
        lo, hi = u.min() - 1e-9, u.max() + 1e-9
        nk = max(2, int(np.ceil((hi - lo) / KNOT_STEP)))
        inner = np.linspace(lo, hi, nk + 1)
        t = np.r_[[lo] * 3, inner, [hi] * 3]
        self.B = interpolate.BSpline.design_matrix(u, t, 3).toarray()
        self.J = self.B.shape[1]
        self.D2 = np.diff(np.eye(self.J), 2, axis=0)
        self.lnv = np.log(self.v)[self.win]
        self.u = u - u.mean()

    def split(self, th):
        J, K = self.J, self.K
        car, c = th[:3], th[3 : 3 + J]
        level = np.r_[0.0, th[3 + J : 2 + J + K]]
        lnN = th[2 + J + K : 2 + J + 2 * K]
        slope = np.r_[0.0, th[2 + J + 2 * K :]] if self.tilt else np.zeros(K)
        return car, c, level, lnN, slope

    def _road(self, th):
        """ln of the road term without the car: level + tilt + shape, per bin."""
        car, c, level, lnN, slope = self.split(th)
        return level[self.win] + slope[self.win] * self.u + self.B @ c

    def nll(self, th):
        car, c, level, lnN, slope = self.split(th)
        h = 1e-5
        g0 = _ln_gain(car, self.f, self.nominal)
        dg = [
            (
                _ln_gain(car + h * e, self.f, self.nominal)
                - _ln_gain(car - h * e, self.f, self.nominal)
            )
            / (2 * h)
            for e in np.eye(3)
        ]
        R = np.exp(g0 - self.lnv + self._road(th))
        N = np.exp(lnN)[self.win]
        P = R + N
        pen = self.smooth * np.sum((self.D2 @ c) ** 2)
        val = np.sum(self.nu * (np.log(P) + self.I / P)) + pen
        w = self.nu * (1 / P - self.I / P**2)
        wr = w * R
        grad = np.concatenate([
            [np.sum(wr * d) for d in dg],
            self.B.T @ wr + 2 * self.smooth * self.D2.T @ (self.D2 @ c),
            np.bincount(self.win, wr, self.K)[1:],
            np.bincount(self.win, w * N, self.K),
            np.bincount(self.win, wr * self.u, self.K)[1:] if self.tilt else [],
        ])  # fmt: skip
        return val, grad

    def start(self, car):
        """A start for the road given a car: the floor from the top third of the band, the
        shape and levels by penalised least squares on ln(I - floor) - ln gain."""
        top = self.f > 0.67 * self.f.max()
        lnN = np.array([np.log(0.5 * np.median(self.I[(self.win == k) & top]) + 1e-30)
                        for k in range(self.K)])  # fmt: skip
        y = np.log(np.maximum(self.I - np.exp(lnN)[self.win], 0.1 * self.I))
        y -= _ln_gain(car, self.f, self.nominal) - self.lnv
        L = np.zeros((self.f.size, self.K - 1))
        rows = self.win > 0
        L[rows, self.win[rows] - 1] = 1.0
        X = np.hstack([self.B, L, L * self.u[:, None]] if self.tilt else [self.B, L])
        reg = np.zeros((X.shape[1], X.shape[1]))
        reg[: self.J, : self.J] = self.D2.T @ self.D2
        sol = np.linalg.solve(X.T @ X + reg + 1e-8 * np.eye(X.shape[1]), X.T @ y)
        J, K = self.J, self.K
        return np.r_[car, sol[: J + K - 1], lnN, sol[J + K - 1 :]]

    def bounds(self, m1=None):
        """L-BFGS-B's bounds; ``m1`` (kg): the mass held there."""
        lo, hi = car_bounds(self.nominal)
        if m1 is not None:
            lo[0] = hi[0] = np.log(m1)
        lnI = np.log(self.I)
        b = list(zip(lo, hi)) + [(None, None)] * (self.J + self.K - 1)
        b += [(lnI.min() - 12, lnI.max() + 2)] * self.K
        return b + [(-4.0, 4.0)] * ((self.K - 1) if self.tilt else 0)

    def fit(self, starts=None, m1=None):
        """The best of L-BFGS-B's searches from ``starts`` (log car), ``m1`` (kg) held if
        given."""
        if starts is None:
            starts = [
                np.log([self.nominal.m1 * m, f, z])
                for m, f, z in itertools.product(*STARTS.values())
            ]
        best = None
        for s in starts:
            s = np.r_[np.log(m1), s[1:]] if m1 is not None else np.asarray(s)
            r = optimize.minimize(self.nll, self.start(s), jac=True,
                                  method="L-BFGS-B", bounds=self.bounds(m1),
                                  options={"maxiter": 3000, "maxfun": 6000})  # fmt: skip
            if best is None or r.fun < best.fun:
                best = r
        return best

    def residual(self, th) -> float:
        """rms over third-octave bands (and windows) of ln(mean I / mean P)."""
        car, lnN = self.split(th)[0], self.split(th)[3]
        P = np.exp(_ln_gain(car, self.f, self.nominal) - self.lnv + self._road(th))
        P += np.exp(lnN)[self.win]
        band = np.floor(3 * np.log2(self.f / self.f.min())).astype(int)
        key = self.win * 1000 + band
        _, inv = np.unique(key, return_inverse=True)
        r = np.log(np.bincount(inv, self.I) / np.bincount(inv, P))
        return float(np.sqrt(np.mean(r**2)))


def report(model: Pooled, res) -> dict:
    car, lnN = model.split(res.x)[0], model.split(res.x)[3]
    lo, hi = car_bounds(model.nominal)
    out = {k: float(v) for k, v in car_of(car).items()}
    out["m1 / nominal"] = out["m1"] / model.nominal.m1
    names = ("m1", "f_body", "zeta")
    out["on bound"] = [n for n, x, a, b in zip(names, car, lo, hi)
                       if x - a < BOUND_TOL or b - x < BOUND_TOL]  # fmt: skip
    lnI = np.log(model.I)
    out["noise floors on bound"] = int(np.sum(lnN - lnI.min() + 12 < BOUND_TOL))
    out["residual (rms ln, 1/3 oct)"] = model.residual(res.x)
    out["converged"] = bool(res.success)
    out["-log L"] = float(res.fun)
    return out


def fit_windows(rows, dt, speeds, band=FIT_BAND_HZ, starts=None, profile=False, **kw) -> dict:
    """The pooled fit of a1 windows ``rows`` (step ``dt`` s, one for all or one per window)
    at ``speeds`` (m/s): :func:`report`'s car and flags. ``starts``: cars (m1 / nominal,
    body frequency Hz, damping ratio) to start from, default the grid :data:`STARTS`.
    ``profile``: also -log L with m1 held at each of :data:`PROFILE_M1` times the nominal."""
    dts = np.broadcast_to(np.asarray(dt, float), (len(rows),))
    bins = [welch_bins(x, d, band) for x, d in zip(rows, dts)]
    model = Pooled(bins, speeds, **kw)
    if starts is not None:
        starts = [np.log([model.nominal.m1 * m, f, z]) for m, f, z in starts]
    best = model.fit(starts)
    out = report(model, best)
    if profile:
        key = "-log L over m1 / nominal, held (minus the best)"
        out[key] = {
            f"{x:.2f}": float(model.fit(starts, x * model.nominal.m1).fun - best.fun)
            for x in PROFILE_M1
        }
    return out


# ------------------------------------------------------------------------------------------
# sim
# ------------------------------------------------------------------------------------------
def sim_windows(speed, cars, n_road, psd, seed):
    """a1 at 100 Hz (s, 30 s each) of every car on ``n_road`` realisations of one road
    spectrum at ``speed``: array (cars, n_road, samples), and its step."""
    b = _module("adaptive_study")
    rr, rn = (np.random.default_rng(s) for s in np.random.SeedSequence([seed, int(speed)]).spawn(2))
    h = b.DT / b.SUB
    dx = speed * h / 2
    n_out = int(round((SIM_WINDOW_S + SIM_DROP_S) / b.DT)) + 1
    x = np.arange(2 * b.SUB * (n_out - 1) + 1) * dx
    road = b._spectral(x.size, dx, psd, rr, True, n_road)
    k = int(round(b.TAPER_M / dx))
    road[:, :k] *= 0.5 * (1 - np.cos(np.pi * np.arange(k) / k))
    nc = len(cars)
    road = np.tile(road, (nc, 1))
    roadd = np.gradient(road, h / 2, axis=-1)
    nom = vehicle.PAPER_CAR
    car = {f: np.repeat([getattr(nom, f) * c[i] for c in cars], n_road)
           for i, f in enumerate(("m1", "k1", "c1"))}  # fmt: skip
    B = nc * n_road
    car.update(m2=np.full(B, nom.m2), k2=np.full(B, nom.k2), c2=np.zeros(B))
    car.update(ratio=np.ones(B), liftoff=False)
    clean, _ = b._simulate(car, road, roadd, h)
    del road, roadd
    a1 = b._noise(clean["a1"], 9.5, rn)
    a1 = signal.decimate(a1, 10, axis=-1)
    a1 = a1[:, int(round(SIM_DROP_S / (10 * b.DT))) :]
    a1 = a1[:, : int(round(SIM_WINDOW_S / (10 * b.DT)))]
    return a1.reshape(nc, n_road, -1), 10 * b.DT


def _truth(c, nom=vehicle.PAPER_CAR) -> dict:
    t = {"m1": nom.m1 * c[0], "k1": nom.k1 * c[1], "c1": nom.c1 * c[2]}
    t["f_body_hz"] = np.sqrt(t["k1"] / t["m1"]) / (2 * np.pi)
    t["zeta"] = t["c1"] / (2 * np.sqrt(t["k1"] * t["m1"]))
    return t


def _sim_row(fits, true, reps) -> dict:
    row = {}
    for k in ("m1", "f_body_hz", "zeta"):
        e = np.array([r[k] / true[k] - 1 for r in fits])
        row[f"{k} rms rel err %"] = float(100 * np.sqrt(np.mean(e**2)))
        row[f"{k} mean rel err %"] = float(100 * np.mean(e))
    row["fits on a car bound"] = sum(bool(r["on bound"]) for r in fits)
    row["residual mean"] = float(np.mean([r["residual (rms ln, 1/3 oct)"] for r in fits]))
    return row


def run_sim(
    reps, seed, roads, speeds, per_speed, smooths, cars=SIM_CARS, band=FIT_BAND_HZ, tilt=False
):
    """Per road, car and smoothing weight: the pooled fit (``per_speed`` windows at each of
    ``speeds``) and the single-speed fit (as many windows at the middle speed)."""
    ri = _module("real_identification")
    b = _module("adaptive_study")
    psds = {"bent": ri.bent_psd(), "iso w=2": b._iso_psd(b.GD_C, 2.0)}
    mid, K = speeds[len(speeds) // 2], per_speed * len(speeds)
    out = []
    for road in roads:
        data, dt = {}, None
        for v in speeds:
            n_road = reps * (K if v == mid else per_speed)
            if road == "mixed":  # windows alternate: bent, ISO w = 2, bent, ...
                parts = [sim_windows(v, cars, n_road // 2, psds[k], seed + i)[0]
                         for i, k in enumerate(("bent", "iso w=2"))]  # fmt: skip
                data[v] = np.stack(parts, axis=2).reshape(len(cars), n_road, -1)
                dt = 10 * b.DT
            else:
                data[v], dt = sim_windows(v, cars, n_road, psds[road], seed)
        for (ci, c), smooth in itertools.product(enumerate(cars), smooths):
            modes = {
                "pooled " + "+".join(f"{v:g}" for v in speeds): [
                    ([data[v][ci, per_speed * r + j] for v in speeds for j in range(per_speed)],
                     [v for v in speeds for _ in range(per_speed)])
                    for r in range(reps)
                ],
                f"single {mid:g}": [
                    ([data[mid][ci, K * r + j] for j in range(K)], [mid] * K) for r in range(reps)
                ],
            }  # fmt: skip
            for mode, sets in modes.items():
                fits = [
                    fit_windows(rows, dt, v, band, smooth=smooth, tilt=tilt) for rows, v in sets
                ]
                row = {"road": road, "car (m1,k1,c1)/nom": list(c), "fit": mode}
                row.update(smooth=smooth, tilt=tilt, windows=K, reps=reps)
                row.update(_sim_row(fits, _truth(c), reps))
                print(json.dumps(row), flush=True)
                out.append(row)
    return out


# ------------------------------------------------------------------------------------------
# real
# ------------------------------------------------------------------------------------------
def run_real(root: Path, band=FIT_BAND_HZ, smooth=SMOOTH, tilt=False, profile=False, k2=1.0):
    """Each run's windows pooled, then all runs'; ``k2``: the tyre's stiffness assumed, times
    the nominal's (a diagnostic: the model's m2 and k2 are the nominal car's)."""
    car = vehicle.PAPER_CAR.replace(k2=vehicle.PAPER_CAR.k2 * k2)
    kw = dict(smooth=smooth, tilt=tilt, nominal=car)
    ri = _module("real_identification")
    out, allrows, alldt, allv = [], [], [], []
    for folder in sorted(p for p in root.iterdir() if (p / "Accelerometer.csv").is_file()):
        a1, dt, speed = ri.read_phyphox(folder)
        rows, speeds = ri.windows(a1, dt, speed)
        if len(rows) < 2:
            continue
        rec = {
            "run": folder.name,
            "windows": len(rows),
            "speed min/max": [min(speeds), max(speeds)],
        }
        rec.update(fit_windows(rows, dt, speeds, band, profile=profile, **kw))
        print(json.dumps(rec), flush=True)
        out.append(rec)
        allrows += rows
        alldt += [dt] * len(rows)
        allv += speeds
    m1 = np.array([r["m1"] for r in out])
    spread = {"spread of m1 across runs": {"max/min - 1": float(m1.max() / m1.min() - 1),
              "relative sd": float(m1.std(ddof=1) / m1.mean())}}  # fmt: skip
    print(json.dumps(spread), flush=True)
    out.append(spread)
    rec = {"run": "all pooled", "windows": len(allrows), "speed min/max": [min(allv), max(allv)]}
    rec.update(fit_windows(allrows, alldt, allv, band, **kw))
    print(json.dumps(rec), flush=True)
    out.append(rec)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=("sim", "real"))
    ap.add_argument("folder", nargs="?", type=Path)
    ap.add_argument("--reps", type=int, default=8)
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--roads", nargs="+", default=["bent", "iso w=2"], help="or mixed")
    ap.add_argument("--speeds", nargs="+", type=float, default=list(SIM_SPEEDS))
    ap.add_argument("--per-speed", type=int, default=2, help="sim: windows per speed")
    ap.add_argument("--smooth", nargs="+", type=float, default=[SMOOTH])
    ap.add_argument("--band", nargs=2, type=float, default=list(FIT_BAND_HZ), help="Hz")
    ap.add_argument("--profile", action="store_true", help="real: -log L over held m1")
    ap.add_argument("--k2", type=float, default=1.0, help="real: tyre stiffness / nominal")
    ap.add_argument("--tilt", action="store_true", help="a power-law tilt per window")
    ap.add_argument("--cars", type=int, default=len(SIM_CARS), help="sim: the first N cars")
    a = ap.parse_args()
    if a.what == "sim":
        run_sim(
            a.reps,
            a.seed,
            a.roads,
            a.speeds,
            a.per_speed,
            a.smooth,
            SIM_CARS[: a.cars],
            tuple(a.band),
            a.tilt,
        )
    else:
        run_real(a.folder, tuple(a.band), a.smooth[0], a.tilt, a.profile, a.k2)


if __name__ == "__main__":
    main()
