"""Measure the physical facts the design rests on (docs/design.md, "What the physics allows").

Class C roads (spectral method, dx = 0.05 m, first 5 m tapered), 140 m runs at 15 m/s,
dt = 1e-3 s, the paper's car (Table 1) as both true and nominal vehicle; band-limited
relative error (``roadest.metrics.relative_error``) on the central 100 m, percent, mean and
max over the samples. It prints:

1. ``wiener`` with the right car, clean and at 9.5 dB SNR on a1, in the default band
   (0.05 to 1 cycles/m) and over the whole ISO 8608 band (0.011 to 2.83 cycles/m): how much
   of the road the sprung acceleration carries at all.
2. An ORACLE that is not an estimator: the least-squares fit of the true road onto the span
   of the observed channels (fitted on the band-passed central window, so it is the best any
   fixed linear mix of those channels can do). Spans: ``ica``'s time-delay embedding of a1
   (4 channels, 0.05 s apart), the three sensors a1, a2, deflection, and the simulation's
   x1, x2, a1, a2 (displacements a vehicle does not record). This is the kind of step that
   can make a method "reconstruct" a road: it needs the true road.
3. The size of the ``m1 a1 / k2`` term of the wheel equation relative to the road in band:
   the road error per unit relative error of m1 when the rest of the car is right.

    .venv/bin/python experiments/physics.py [--samples 50] [--seed 11]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from roadest import estimators, iso8608, metrics, noise, vehicle

DT, DX, SPEED = 1e-3, 0.05, 15.0  # s, m, m/s
LENGTH, TAPER, MARGIN = 140.0, 5.0, 20.0  # m
ISO_BAND = iso8608.ISO_BAND
CAR = vehicle.PAPER_CAR


def simulate(n_samples: int, seed: int):
    """Roads on the time grid and the car's response (clean), common to every measurement."""
    rng = np.random.default_rng(seed)
    profiles = iso8608.profile("C", LENGTH, DX, rng, n_profiles=n_samples)
    road = vehicle.road_to_time(iso8608.taper(profiles, DX, TAPER), DX, SPEED, DT)
    return road, vehicle.simulate(CAR, road, DT), rng


def embedding(a1: np.ndarray, channels: int = 4, lag_s: float = 0.05) -> list[np.ndarray]:
    """a1 and its delayed copies (zeros before t = 0), as ``ica`` builds its channels."""
    lag = int(round(lag_s / DT))
    out = []
    for j in range(channels):
        x = np.zeros_like(a1)
        x[..., j * lag :] = a1[..., : a1.shape[-1] - j * lag]
        out.append(x)
    return out


def span_fit(road: np.ndarray, channels: list[np.ndarray]) -> np.ndarray:
    """ORACLE: per sample, the least-squares mix of ``channels`` closest to the true road in
    the default band over the central window."""
    keep = slice(int(MARGIN / SPEED / DT), road.shape[-1] - int(MARGIN / SPEED / DT))
    target = metrics.bandpass(road, DT, SPEED)[:, keep]
    basis = np.stack([metrics.bandpass(c, DT, SPEED)[:, keep] for c in channels], axis=-1)
    raw = np.stack(channels, axis=-1)
    fitted = np.empty_like(road)
    for i in range(road.shape[0]):
        coef, *_ = np.linalg.lstsq(basis[i], target[i], rcond=None)
        fitted[i] = raw[i] @ coef
    return fitted


def summary(err: np.ndarray) -> str:
    return f"{err.mean():.2f} / {err.max():.2f}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--samples", type=int, default=50, help="roads (default 50)")
    parser.add_argument("--seed", type=int, default=11, help="seed (default 11)")
    args = parser.parse_args(argv)
    if args.samples < 1:
        parser.error("--samples must be >= 1")
    road, resp, rng = simulate(args.samples, args.seed)
    clean = resp.sensors()
    noisy = {k: noise.add_noise(v, 9.5, rng) for k, v in clean.items()}
    print(f"class C, {SPEED:g} m/s, {args.samples} roads of {LENGTH:g} m, seed {args.seed}")
    print("relative error in %, mean / max\n")
    print("1. wiener, right car        default band   ISO band")
    for label, obs in (("clean", clean), ("9.5 dB", noisy)):
        est = estimators.estimate("wiener", {"a1": obs["a1"]}, DT, SPEED, CAR)
        band = metrics.relative_error(road, est, DT, SPEED, margin_m=MARGIN)
        iso = metrics.relative_error(road, est, DT, SPEED, band=ISO_BAND, margin_m=MARGIN)
        print(f"   {label:8s}                 {summary(band):14s} {summary(iso)}")
    print("\n2. ORACLE least-squares fit of the true road onto a span   clean   9.5 dB")
    spans = {
        "a1 embedded (4 channels, 0.05 s)": lambda o: embedding(o["a1"]),
        "a1, a2, deflection": lambda o: [o["a1"], o["a2"], o["deflection"]],
        "x1, x2, a1, a2 (simulation only)": lambda o: [resp.x1, resp.x2, o["a1"], o["a2"]],
    }
    for label, channels in spans.items():
        errs = [
            metrics.relative_error(road, span_fit(road, channels(o)), DT, SPEED, margin_m=MARGIN)
            for o in (clean, noisy)
        ]
        print(f"   {label:34s} {summary(errs[0]):14s} {summary(errs[1])}")
    term = metrics.relative_error(road, road + CAR.m1 * resp.a1 / CAR.k2, DT, SPEED)
    print(f"\n3. ||m1 a1 / k2|| / ||road|| in band: {term.mean() / 100:.3f} (mean over samples)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
