"""Measure the ``adaptive`` estimator's goal table (docs/adaptive.md).

Every cell is a cell of the study drawn as its workflow draws it
(:func:`roadest.study.simulate` on the default config, with the cell's seed and road
method): class C roads (ISO 8608, dx = 0.05 m, first 5 m tapered), 140 m runs, dt = 1e-3 s,
metrics on the central 100 m (margin_m = 20) in the default band (0.05 to 1 cycles/m); the
varied parameters of m1, k1 and c1 drawn uniformly within +-var % of the paper's car; white
noise at the cell's SNR on every recorded sensor. Common random numbers: every cell uses the
same roads, the same vehicle draws (scaled by var) and the same noise seeds.

Per cell it reports, over the samples: the band-limited relative error of ``adaptive``
(mean, 95th percentile, max), of the nominal ``wiener`` estimator, and of a reference that
is *not* an estimator: :func:`roadest.estimators.wiener.oracle_bound`, the multichannel
Wiener filter given the true vehicle, the road's true spectrum and the true noise PSDs (an
oracle bound on what identification can reach; it uses the truth and is labelled so), the
RMS relative errors of the identified m1, k1/m1 and c1/m1, the flag count, and the cost of
``adaptive`` per sample (best of three calls on a batch of 50 samples, wall clock and CPU
time).

With ``--realism`` it runs instead the realism bench: an independent simulation
(no roadest simulator: its own road synthesis, a nonlinear quarter car with an asymmetric
damper, tyre damping and lift-off integrated by RK4, a 100 Hz logger, noise) of roads, cars
and loggers the estimator's model does not describe (:data:`REALISM`).

Usage::

    .venv/bin/python experiments/adaptive_study.py            # every cell, 500 samples
    .venv/bin/python experiments/adaptive_study.py --samples 50 --cells goal a1
    .venv/bin/python experiments/adaptive_study.py --realism --samples 100 --seed 3 [--liftoff]
    .venv/bin/python experiments/adaptive_study.py --study-bound --samples 500
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import time

import numpy as np

from roadest import config, estimators, iso8608, logger_model, metrics, noise, vehicle
from roadest.estimators import wiener
from roadest.study import chain, conditions, design

DT = 1e-3
DX = 0.05
LENGTH_M = 140.0
MARGIN_M = 20.0
TAPER_M = 5.0
ALL = ("a1", "a2", "deflection")


@dataclasses.dataclass(frozen=True)
class Cell:
    name: str
    var_pct: float = 60.0
    speed_kmh: float = 54.0
    snr_db: float = 9.5
    sensors: tuple[str, ...] = ALL
    road_method: str = "spectral"
    params: str = "mkc"
    m2_factor: float = 1.0  # true m2 / nominal (the estimator assumes the nominal m2)
    k2_factor: float = 1.0  # true k2 / nominal


CELLS = [
    Cell("goal"),
    Cell("var0", var_pct=0.0),
    Cell("var20", var_pct=20.0),
    Cell("var40", var_pct=40.0),
    Cell("a1", sensors=("a1",)),
    Cell("a1+a2", sensors=("a1", "a2")),
    Cell("a1+deflection", sensors=("a1", "deflection")),
    Cell("snr3.5", snr_db=3.5),
    Cell("clean", snr_db=np.inf),
    Cell("20kmh", speed_kmh=20.0),
    Cell("50kmh", speed_kmh=50.0),
    Cell("100kmh", speed_kmh=100.0),
    Cell("gaussian-road", road_method="white_noise"),
    # Cells of the default study (config/config.yaml) where the nominal model is least wrong.
    Cell("m20-clean", var_pct=20.0, snr_db=np.inf, params="m"),
    Cell("k20-clean", var_pct=20.0, snr_db=np.inf, params="k"),
    Cell("c20-clean", var_pct=20.0, snr_db=np.inf, params="c"),
    Cell("snr0.9", snr_db=0.9),
    # Outside the model: the real unsprung mass or tyre stiffness differs from the nominal.
    Cell("m2+20%", m2_factor=1.2),
    Cell("k2+10%", k2_factor=1.1),
]


def study_config(seed: int, cell: Cell) -> config.Config:
    """The default study's configuration with the cell's seed, road method and (outside the
    model) true unsprung mass and tyre stiffness: the study's nominal car scaled, while the
    estimators are given the paper's car."""
    raw = config.read_yaml(config.DEFAULT)
    raw["seed"] = int(seed)
    raw["road_method"] = cell.road_method
    if cell.road_method != "spectral":  # the other method models w = 2 only
        keep = [c for c, s in raw["conditions"].items() if "waviness" not in s.get("road", {})]
        raw["conditions"] = {c: raw["conditions"][c] for c in keep}
        realism = raw["studies"]["realism"]
        realism["conditions"] = [c for c in realism["conditions"] if c in keep or c == "paper"]
    car = dict(raw["nominal_car"])
    car["m2"] *= cell.m2_factor
    car["k2"] *= cell.k2_factor
    raw["nominal_car"] = car
    return config.validate(raw)


def recordings(cell: Cell, n: int, seed: int, condition: str = "paper"):
    """One cell's first ``n`` samples as the study's workflow draws them
    (:func:`roadest.study.simulate`, class C, 140 m runs, the default config with
    :func:`study_config`'s changes): the true road on the recorded grid, the true cars, the
    recorded sensors of the cell, the speed, the step and the clean signals as recorded."""
    cfg = study_config(seed, cell)
    sim = chain.simulate(
        cfg,
        design.Cell("C", cell.params, cell.var_pct, cell.speed_kmh, cell.snr_db, condition),
        np.arange(n),
    )
    spec = conditions.spec_of(cfg.conditions, condition).get("recorder", {})
    clean, _ = conditions.record(
        {k: v.astype(float) for k, v in sim.responses.items()}, cfg.dt, spec
    )
    obs = {s: sim.observed[s].astype(float) for s in cell.sensors}
    return sim.true_road.astype(float), sim.car, obs, sim.speed, sim.dt, clean


def oracle(
    obs: dict,
    clean: dict,
    snr_db: float,
    dt: float,
    speed: float,
    car,
    *,
    gd_n0: float = iso8608.GD_N0["C"],
    waviness: float = 2.0,
    gain=None,
    force=None,
    noise_dt: float | None = None,
) -> np.ndarray:
    """ORACLE reference, not an estimator: :func:`roadest.estimators.wiener.oracle_bound`
    given the true car ``car``, the road's true spectrum (``gd_n0``, ``waviness``) and the
    true white-noise PSDs, ``2 dt sigma^2`` with sigma from ``snr_db`` against each clean
    signal's power (``noise_dt``: the step the noise was added at, default ``dt``; a clean
    cell gets float32's rounding, 6e-8 of the signal's rms). None of adaptive's code.
    """
    h = dt if noise_dt is None else noise_dt
    N = {}
    for s in obs:
        sig = clean[s]
        sd = (
            noise.noise_std(sig, snr_db) if np.isfinite(snr_db)
            else 6e-8 * np.sqrt(np.mean(sig**2, axis=-1))
        )  # fmt: skip
        N[s] = 2 * h * np.asarray(sd) ** 2
    return wiener.oracle_bound(obs, dt, speed, car, gd_n0, N, waviness=waviness, gain=gain,
                               force=force)  # fmt: skip


def batch_cost(obs: dict, speed: float, repeats: int = 3) -> tuple[float, float]:
    """Seconds per sample of ``adaptive`` on one batch: best wall-clock and best CPU time.

    CPU time (``time.process_time``) is the robust figure on a shared machine; the two agree
    on an idle one (numpy's FFT and elementwise work run on one thread here).
    """
    wall = cpu = np.inf
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        estimators.estimate("adaptive", obs, DT, speed, vehicle.PAPER_CAR)
        wall = min(wall, time.perf_counter() - t0)
        cpu = min(cpu, time.process_time() - c0)
    n = next(iter(obs.values())).shape[0]
    return wall / n, cpu / n


def run_cell(cell: Cell, n: int, seed: int) -> dict:
    road, car, obs, speed, dt, clean = recordings(cell, n, seed)
    nominal = vehicle.PAPER_CAR
    est, info = estimators.estimate_with_info("adaptive", obs, dt, speed, nominal)
    cost = batch_cost({s: x[:50] for s, x in obs.items()}, speed)
    err = metrics.relative_error(road, est, dt, speed, margin_m=MARGIN_M)
    err_w = metrics.relative_error(
        road, estimators.estimate("wiener", obs, dt, speed, nominal), dt, speed, margin_m=MARGIN_M
    )
    waviness = 2.0  # the ISO 8608 law of both road methods
    bound = oracle(obs, clean, cell.snr_db, dt, speed, car, waviness=waviness)
    err_b = metrics.relative_error(road, bound, dt, speed, margin_m=MARGIN_M)

    def rms(a, b):
        return float(100.0 * np.sqrt(np.mean((a / b - 1.0) ** 2)))

    return {
        "cell": cell.name,
        "sensors": "+".join(cell.sensors),
        "param": cell.params,
        "var %": cell.var_pct,
        "km/h": cell.speed_kmh,
        "SNR dB": cell.snr_db,
        "road": cell.road_method,
        "m2, k2 / nominal": f"{cell.m2_factor:g}, {cell.k2_factor:g}",
        "mean %": float(err.mean()),
        "p95 %": float(np.percentile(err, 95)),
        "max %": float(err.max()),
        "wiener mean %": float(err_w.mean()),
        "true-vehicle bound mean % (oracle)": float(err_b.mean()),
        "bound max %": float(err_b.max()),
        "m1 rms %": rms(info["m1"], car.m1),
        "k1/m1 rms %": rms(info["k1"] / info["m1"], car.k1 / car.m1),
        "c1/m1 rms %": rms(info["c1"] / info["m1"], car.c1 / car.m1),
        "flagged": int(info["flag"].sum()),
        "worst: m1, k1, c1 / nominal": ", ".join(
            f"{getattr(car, k)[np.argmax(err)] / getattr(nominal, k):.2f}"
            for k in ("m1", "k1", "c1")
        ),
        "ms/sample (wall)": 1e3 * cost[0],
        "ms/sample (cpu)": 1e3 * cost[1],
    }


# --------------------------------------------------------------------------------------------
# The realism bench: an independent simulation, none of roadest's simulators.
#
# Roads by spectral synthesis here, the quarter car (asymmetric damper, tyre damping, gravity
# and tyre lift-off) integrated by a vectorised RK4 of its own at 4 kHz (checked against
# scipy.integrate.solve_ivp and scipy.signal.lsim to about 1e-5), noise and the logger here
# too; only roadest.metrics scores. Positions from static equilibrium, x up, d = x1 - x2
# (extension > 0, compression d' < 0).
# --------------------------------------------------------------------------------------------
G = 9.81
GD_C = 256e-6
SIM_SPEED = 15.0
SUB = 4  # RK4 steps per 1 kHz output sample
ISO_BAND_SIM = (0.011, 8.0)
"""Band of the bench's stochastic roads, cycles/m: ISO 8608's law continued past 2.83 (real
roads have shorter waves too; they make a 100 Hz logger's top band not noise only)."""


def _spectral(n_pts, dx, psd, rng, gaussian=True, n_samples=1):
    """Road of a one-sided spatial PSD ``psd(n)`` (m^3): Gaussian coefficients (a random
    process, Rayleigh amplitudes) or random phases with deterministic amplitudes
    (``gaussian=False``, like ``iso8608.profile(method="spectral")``), on twice the length."""
    import scipy.fft

    N = int(scipy.fft.next_fast_len(int(2.0 * n_pts)))
    n = np.fft.rfftfreq(N, dx)
    S = np.zeros_like(n)
    S[1:] = psd(n[1:])
    dn = 1.0 / (N * dx)
    if gaussian:
        a = rng.standard_normal((n_samples, n.size)) * np.sqrt(S * dn)
        b = rng.standard_normal((n_samples, n.size)) * np.sqrt(S * dn)
    else:
        ph = rng.uniform(0, 2 * np.pi, (n_samples, n.size))
        a, b = np.sqrt(2 * S * dn) * np.cos(ph), np.sqrt(2 * S * dn) * np.sin(ph)
    return np.fft.irfft((N / 2.0) * (a - 1j * b), n=N, axis=-1)[:, :n_pts]


def _iso_psd(gd, w):
    lo, hi = ISO_BAND_SIM
    return lambda n: np.where((n >= lo) & (n <= hi), gd * (n / iso8608.N0) ** (-w), 0.0)


def _envelope(feature, dx, width=0.25):
    """The tyre's enveloping: a centred 250 mm moving average."""
    k = max(1, int(round(width / dx)))
    return np.apply_along_axis(lambda r: np.convolve(r, np.ones(k) / k, mode="same"), -1, feature)


def _pothole(x, x0, length, depth):
    return np.where((x >= x0) & (x < x0 + length), -depth, 0.0)


def _hump(x, x0, length, height):
    u = (x - x0) / length
    return np.where((u >= 0) & (u <= 1), 0.5 * height * (1 - np.cos(2 * np.pi * u)), 0.0)


def _road_events(B, x, dx, rng):
    """ISO w = 2 class C, one 3 cm pothole 0.4-1 m long and one 5 cm (1 - cos) hump 1-3 m
    long, one in 30-60 m and the other in 75-105 m (order random), both enveloped."""
    r = _spectral(x.size, dx, _iso_psd(GD_C, 2.0), rng, True, B)
    feats = np.zeros_like(r)
    for i in range(B):
        xp, xh = rng.uniform(30, 60), rng.uniform(75, 105)
        if rng.uniform() < 0.5:
            xp, xh = xh, xp
        lp, lh = rng.uniform(0.4, 1.0), rng.uniform(1.0, 3.0)
        feats[i] += _pothole(x, xp, lp, 0.03) + _hump(x, xh, lh, 0.05)
    return r + _envelope(feats, dx)


def _road_measured_like(B, x, dx, rng, kinds=("one", "two")):
    """SYNTHETIC measured-like road (no real profilometer data here): non-stationary,
    non-Gaussian, not one power law.

    Segments 15-50 m long, each an independent Gaussian road with its own level
    (Gd(n0) = 256e-6 2^U(-2, 2): classes B to D around C) and spectrum: one slope
    w ~ U(1.6, 3.0), or (when "two" is in ``kinds``, half the segments) two slopes, w1 ~
    U(2.4, 3.4) below a break at n_b ~ U(0.08, 0.4) cycles/m and w2 ~ U(1.4, 2.2) above,
    cross-faded over 2 m; transverse joints (Poisson, one per 12 m: 2-4 cm wide cracks 5-15 mm
    deep, or step faults of +-2-6 mm) and patches (one per 40 m, 1-4 m long, +-5-15 mm, 0.3 m
    ramps), every discrete feature enveloped by the tyre.
    """
    out = np.zeros((B, x.size))
    L = x[-1]
    for i in range(B):
        edges = [0.0]
        while edges[-1] < L:
            edges.append(edges[-1] + rng.uniform(15, 50))
        total, weight = np.zeros(x.size), np.zeros(x.size)
        for a, b in zip(edges[:-1], edges[1:]):
            gd = GD_C * 2.0 ** rng.uniform(-2, 2)
            if (rng.uniform() < 0.5 or "two" not in kinds) and "one" in kinds:
                psd = _iso_psd(gd, rng.uniform(1.6, 3.0))
            else:
                nb, w1, w2 = rng.uniform(0.08, 0.4), rng.uniform(2.4, 3.4), rng.uniform(1.4, 2.2)
                gb = gd * (nb / iso8608.N0) ** -2.0

                def psd(n, nb=nb, w1=w1, w2=w2, gb=gb):
                    s = np.where(n < nb, gb * (n / nb) ** -w1, gb * (n / nb) ** -w2)
                    return np.where((n >= ISO_BAND_SIM[0]) & (n <= ISO_BAND_SIM[1]), s, 0.0)

            seg = _spectral(x.size, dx, psd, rng, True, 1)[0]
            win = np.sin(0.5 * np.pi * np.clip(np.minimum((x - a + 1) / 2, (b + 1 - x) / 2), 0, 1))
            total += win**2 * seg
            weight += win**4
        total /= np.sqrt(np.maximum(weight, 1e-12))
        feats = np.zeros(x.size)
        xj = 0.0
        while (xj := xj + rng.exponential(12.0)) <= L:
            if rng.uniform() < 0.6:
                feats += _pothole(x, xj, rng.uniform(0.02, 0.04), rng.uniform(0.005, 0.015))
            else:
                feats += np.where(x >= xj, rng.choice([-1, 1]) * rng.uniform(0.002, 0.006), 0.0)
        xp = 0.0
        while (xp := xp + rng.exponential(40.0)) <= L:
            ln, h = rng.uniform(1, 4), rng.choice([-1, 1]) * rng.uniform(0.005, 0.015)
            feats += h * np.clip(np.minimum(x - xp, xp + ln - x) / 0.3, 0, 1)
        out[i] = total + _envelope(feats[None], dx)[0]
    return out


def _rhs(car, y, r, rd):
    x1, x2, v1, v2 = y
    d, dv = x1 - x2, v1 - v2
    cc = 2 * car["c1"] / (1 + car["ratio"])  # compression; rebound is ratio times it
    fs = car["k1"] * d + np.where(dv > 0, cc * car["ratio"], cc) * dv
    ft = car["k2"] * (r - x2) + car["c2"] * (rd - v2)  # dynamic tyre force
    if car["liftoff"]:
        ft = np.maximum(ft, -(car["m1"] + car["m2"]) * G)  # the contact force is >= 0
    a1, a2 = -fs / car["m1"], (fs + ft) / car["m2"]
    return np.stack([v1, v2, a1, a2]), a1, a2, ft


def _simulate(car, road, roadd, h):
    """Classical RK4 with step h; ``road``, ``roadd`` on the grid of h/2; outputs every SUB-th
    step (1 kHz) and the fraction of the run spent in the air per sample."""
    B, nf = road.shape
    n_steps = (nf - 1) // 2
    y = np.zeros((4, B))
    n_out = n_steps // SUB + 1
    out = {k: np.empty((B, n_out)) for k in ("a1", "a2", "deflection")}
    air = np.zeros(B)
    for i in range(n_steps + 1):
        if i % SUB == 0:
            _, a1, a2, ft = _rhs(car, y, road[:, 2 * i], roadd[:, 2 * i])
            j = i // SUB
            out["a1"][:, j], out["a2"][:, j], out["deflection"][:, j] = a1, a2, y[0] - y[1]
            air += ft <= -(car["m1"] + car["m2"]) * G + 1e-9
        if i == n_steps:
            break
        r0, rm, r1 = road[:, 2 * i], road[:, 2 * i + 1], road[:, 2 * i + 2]
        d0, dm, d1 = roadd[:, 2 * i], roadd[:, 2 * i + 1], roadd[:, 2 * i + 2]
        k1 = _rhs(car, y, r0, d0)[0]
        k2 = _rhs(car, y + 0.5 * h * k1, rm, dm)[0]
        k3 = _rhs(car, y + 0.5 * h * k2, rm, dm)[0]
        k4 = _rhs(car, y + h * k3, r1, d1)[0]
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return out, air / n_out


def _logger(sig, rate, dt=DT):
    """A logger: 4th-order Butterworth anti-alias at 0.4 of its rate (zero phase), then every
    k-th sample."""
    from scipy import signal as sps

    sos = sps.butter(4, 0.4 * rate, fs=1 / dt, output="sos")
    return sps.sosfiltfilt(sos, sig, axis=-1)[:, :: int(round(1 / (rate * dt)))]


def _logger_gain(f, rate, dt=DT):
    """The response of :func:`_logger`'s zero-phase filter (forward and back) at ``f`` Hz,
    ``|H(f)|^2``."""
    from scipy import signal as sps

    sos = sps.butter(4, 0.4 * rate, fs=1 / dt, output="sos")
    return np.abs(sps.sosfreqz(sos, worN=np.asarray(f, float), fs=1 / dt)[1]) ** 2


def _noise(sig, snr_db, rng):
    sigma = np.sqrt(np.mean(sig**2, -1) / 10 ** (snr_db / 10))
    return sig + sigma[:, None] * rng.standard_normal(sig.shape)


REALISM = {
    "ISO w = 2": dict(road="iso", w=2.0),
    "ISO w = 1.5": dict(road="iso", w=1.5),
    "ISO w = 2.5": dict(road="iso", w=2.5),
    "ISO w = 3": dict(road="iso", w=3.0),
    "ISO w = 2, harmonics": dict(road="iso", w=2.0, gaussian=False),
    "ISO w = 1.5, harmonics": dict(road="iso", w=1.5, gaussian=False),
    "ISO w = 3, harmonics": dict(road="iso", w=3.0, gaussian=False),
    "measured-like A (one-slope segments)": dict(road="measured", kinds=("one",)),
    "measured-like A, nominal car": dict(road="measured", kinds=("one",), var=0.0),
    "measured-like B (one- and two-slope segments)": dict(road="measured"),
    "measured-like B, nominal car": dict(road="measured", var=0.0),
    "ISO + 3 cm pothole + 5 cm hump": dict(road="events"),
    "tyre damping c2 = 300 N s/m": dict(road="iso", c2=300.0),
    "damper 1:3 compression:rebound": dict(road="iso", ratio=3.0),
    "100 Hz logger, noise after sampling": dict(road="iso", rate=100.0),
    "100 Hz logger, sensor noise before the anti-alias filter": dict(
        road="iso", rate=100.0, noise_first=True
    ),
}
"""The bench's conditions: each one departure from the paper's world (9.5 dB on a1, a2 and
the deflection, class C level, 15 m/s, m1, k1, c1 +-60 % unless 'nominal car')."""


def realism_recordings(cond: str, n: int, seed: int, liftoff: bool) -> dict:
    """One condition of :data:`REALISM`: truth, observed sensors, dt, true cars, air time,
    the clean signals the noise was set against (``reference``, at step ``noise_dt``) and the
    logger's power gain ``gain(f)`` (None without a logger)."""
    spec = dict(road="iso", w=2.0, c2=0.0, ratio=1.0, rate=None, var=0.6)
    spec.update(REALISM[cond])
    rr, rc, rn = (np.random.default_rng(s) for s in np.random.SeedSequence([seed, 14]).spawn(3))
    h = DT / SUB
    dx = SIM_SPEED * h / 2
    n_out = int(np.floor(LENGTH_M / SIM_SPEED / DT)) + 1
    x = np.arange(2 * SUB * (n_out - 1) + 1) * dx
    if spec["road"] == "iso":
        road = _spectral(x.size, dx, _iso_psd(GD_C, spec["w"]), rr, spec.get("gaussian", True), n)
    elif spec["road"] == "events":
        road = _road_events(n, x, dx, rr)
    else:
        road = _road_measured_like(n, x, dx, rr, spec.get("kinds", ("one", "two")))
    k = int(round(TAPER_M / dx))
    road[:, :k] *= 0.5 * (1 - np.cos(np.pi * np.arange(k) / k))
    roadd = np.gradient(road, h / 2, axis=-1)
    u = rc.uniform(-1, 1, (3, n))
    nominal = vehicle.PAPER_CAR
    car = {
        f: getattr(nominal, f) * (1 + spec["var"] * u[i]) for i, f in enumerate(("m1", "k1", "c1"))
    }
    car.update(m2=np.full(n, nominal.m2), k2=np.full(n, nominal.k2), c2=np.full(n, spec["c2"]))
    car.update(ratio=np.full(n, spec["ratio"]), liftoff=liftoff)
    clean, air = _simulate(car, road, roadd, h)
    truth, dt = road[:, :: 2 * SUB], DT
    reference, noise_dt, gain = clean, DT, None
    if spec["rate"]:
        step = int(round(1 / (spec["rate"] * DT)))
        if spec.get("noise_first"):
            noisy = {s: _noise(clean[s], 9.5, rn) for s in ALL}
            obs = {s: _logger(noisy[s], spec["rate"]) for s in ALL}
        else:
            reference = {s: _logger(clean[s], spec["rate"]) for s in ALL}
            obs = {s: _noise(reference[s], 9.5, rn) for s in ALL}
            noise_dt = DT * step
        truth, dt = truth[:, ::step], DT * step
        gain = functools.partial(_logger_gain, rate=spec["rate"])
    else:
        obs = {s: _noise(clean[s], 9.5, rn) for s in ALL}
    return dict(
        truth=truth, obs=obs, dt=dt, car=car, air=air, reference=reference, noise_dt=noise_dt,
        gain=gain, clean=clean, w=spec["w"] if spec["road"] == "iso" else 2.0,
    )  # fmt: skip


def run_realism(cond: str, n: int, seed: int, liftoff: bool) -> dict:
    """adaptive, wiener and the ORACLE true-vehicle bound (:func:`oracle`: the true m1, k1,
    c1, c2, the damper's true force, the logger's filter, the true noise PSDs, in band, and
    class C's ISO 8608 spectrum of the condition's waviness, w = 2 for the roads that follow
    no single law) on one bench condition."""
    d = realism_recordings(cond, n, seed, liftoff)
    obs, dt, car = d["obs"], d["dt"], d["car"]
    nominal = vehicle.PAPER_CAR
    t0 = time.process_time()
    est, info = estimators.estimate_with_info("adaptive", obs, dt, SIM_SPEED, nominal)
    cpu = (time.process_time() - t0) / n
    true_car = nominal.replace(
        m1=car["m1"], k1=car["k1"], c1=car["c1"], m2=car["m2"], k2=car["k2"], c2=car["c2"]
    )
    force = None
    if np.any(car["ratio"] != 1.0):  # delta |d'|, delta = c1 (r - 1) / (r + 1) / m1
        r = car["ratio"]
        rate = np.abs(np.gradient(d["clean"]["deflection"], dt, axis=-1))
        force = (car["c1"] * (r - 1) / (r + 1) / car["m1"])[:, None] * rate
    bound = oracle(
        obs, d["reference"], 9.5, dt, SIM_SPEED, true_car, gd_n0=GD_C, waviness=d["w"],
        gain=d["gain"], force=force, noise_dt=d["noise_dt"],
    )  # fmt: skip

    def score(x):
        return metrics.relative_error(d["truth"], x, dt, SIM_SPEED, margin_m=MARGIN_M)

    err, err_w = score(est), score(estimators.estimate("wiener", obs, dt, SIM_SPEED, nominal))
    err_b = score(bound)
    return {
        "condition": cond,
        "lift-off": "yes" if liftoff else "no",
        "samples in the air %": 100.0 * float(np.mean(d["air"] > 0)),
        "mean %": float(err.mean()),
        "max %": float(err.max()),
        "wiener mean %": float(err_w.mean()),
        "wiener max %": float(err_w.max()),
        "true-vehicle bound mean % (oracle)": float(err_b.mean()),
        "bound max %": float(err_b.max()),
        "m1 rms %": float(100 * np.sqrt(np.mean((info["m1"] / car["m1"] - 1) ** 2))),
        "median waviness": float(np.median(info["waviness"])),
        "priors iso/slope/convex": "/".join(
            str(int(c)) for c in np.bincount(info["prior"], minlength=3)
        ),
        "median damper ratio": float(np.median(info["damper_ratio"])),
        "events per sample": float(np.mean(info["events"])),
        "flagged": int(info["flag"].sum()),
        "ms/sample (cpu)": 1e3 * cpu,
    }


BOUND_CAR_KEYS = ("c2", "damper_ratio")
"""Keys of a condition's ``car`` for which :func:`study_bound` has a bound: linear cars, and
an asymmetric damper, whose true force is removed."""


def study_bound(n: int) -> list[dict]:
    """ORACLE: :func:`oracle` on the default study's realism cells (class C, m1, k1 and c1
    +-60 %, 54 km/h, 9.5 dB), their first ``n`` samples as the workflow draws them
    (:func:`roadest.study.simulate`), beside ``adaptive`` on the same samples, both over
    the samples adaptive does not flag (as Table 9).

    For each condition whose road follows one ISO 8608 law (its waviness given to the
    oracle) and whose car is linear (the paper's, or with tyre damping) or has an
    asymmetric damper (whose true force, from the true deflection's rate, is removed: the
    filter is then given everything but the road); a logger's anti-alias filter is given as
    :func:`roadest.logger_model.antialias_response`.
    """
    cfg = config.load([])
    rows = []
    for cond in cfg.studies["realism"].conditions:
        spec = conditions.spec_of(cfg.conditions, cond)
        car_keys = dict(spec.get("car", {}))
        if set(car_keys) - set(BOUND_CAR_KEYS) or set(spec.get("road", {})) - {"waviness"}:
            continue  # a nonlinear car or a road off the ISO law: no bound here
        cell = design.Cell("C", "mkc", 60.0, 54.0, 9.5, cond)
        sim = chain.simulate(cfg, cell, np.arange(n))
        rec = spec.get("recorder", {})
        clean, _ = conditions.record(
            {k: v.astype(float) for k, v in sim.responses.items()}, cfg.dt, rec
        )
        obs = {k: v.astype(float) for k, v in sim.observed.items()}
        true, dt, speed, car = sim.true_road.astype(float), sim.dt, sim.speed, sim.car
        gain = force = None
        if "rate_hz" in rec:
            gain = functools.partial(
                logger_model.antialias_response, dt=cfg.dt, rate_hz=float(rec["rate_hz"])
            )
        if "damper_ratio" in car_keys:  # delta |d'|, delta = (c_r - c_c) / (2 m1), true d'
            r = float(car_keys["damper_ratio"])
            rate = np.abs(np.gradient(clean["deflection"], dt, axis=-1))
            force = (car.c1 * (r - 1) / (r + 1) / car.m1)[:, None] * rate
        waviness = float(spec.get("road", {}).get("waviness", 2.0))
        bound = oracle(obs, clean, 9.5, dt, speed, car, waviness=waviness, gain=gain, force=force)
        e = metrics.relative_error(true, bound, dt, speed, margin_m=cfg.margin_m)
        est, info = estimators.estimate_with_info("adaptive", obs, dt, speed, cfg.nominal_car)
        err = metrics.relative_error(true, est, dt, speed, margin_m=cfg.margin_m)
        ok = ~info["flag"]
        rows.append(
            {
                "condition": cond,
                "samples": int(ok.sum()),
                "bound mean % (oracle)": float(np.mean(e[ok])),
                "bound max %": float(np.max(e[ok])),
                "adaptive mean %": float(np.mean(err[ok])),
                "adaptive max %": float(np.max(err[ok])),
            }
        )
    return rows


def markdown(rows: list[dict]) -> str:
    keys = list(rows[0])
    out = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    for r in rows:
        out.append(
            "| "
            + " | ".join(f"{r[k]:.1f}" if isinstance(r[k], float) else str(r[k]) for k in keys)
            + " |"
        )
    return "\n".join(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=500)
    parser.add_argument("--seed", type=int, default=2026)
    parser.add_argument(
        "--cells", nargs="*", default=[c.name for c in CELLS], choices=[c.name for c in CELLS]
    )
    parser.add_argument(
        "--realism",
        nargs="*",
        choices=list(REALISM),
        help="run these conditions of the independent realism bench instead (none named: all)",
    )
    parser.add_argument("--liftoff", action="store_true", help="bench: the tyre may leave the road")
    parser.add_argument(
        "--study-bound",
        action="store_true",
        help="ORACLE: the true-vehicle bound on the default study's realism cells (their first"
        " --samples samples, drawn as the workflow draws them) instead",
    )
    args = parser.parse_args()
    rows = []
    if args.study_bound:
        rows = study_bound(args.samples)
        print(f"ORACLE true-vehicle bound on the study's first {args.samples} samples per cell")
        print(markdown(rows))
        return
    if args.realism is not None:
        for cond in args.realism or list(REALISM):
            rows.append(run_realism(cond, args.samples, args.seed, args.liftoff))
            print(markdown(rows[-1:]).splitlines()[-1], flush=True)
        print(f"\n{args.samples} samples per condition, seed {args.seed}")
        print(markdown(rows))
        return
    for cell in CELLS:
        if cell.name in args.cells:
            rows.append(run_cell(cell, args.samples, args.seed))
            print(markdown(rows[-1:]).splitlines()[-1], flush=True)
    print()
    print(f"{args.samples} samples per cell, seed {args.seed}")
    print(markdown(rows))


if __name__ == "__main__":
    main()
