"""Regenerate the "what works" table of docs/estimators.md.

Class C roads, 15 m/s, 9.5 dB SNR on every sensor (each against its own power), the true
vehicle off the nominal (paper's Table 1) by +-p % uniform on m1, k1 and c1 together
(independent draws), p = 0, 20, 40, 60; 100 samples; runs of 140 m (dx = 0.05 m, the first
5 m tapered), dt = 1e-3 s; band-limited relative error (0.05 to 1 cycles/m) on the central
window (20 m margins), mean and max per estimator. Oracles get the true road and are marked.

Common random numbers: the same roads, the same uniform draws (scaled by p) and the same
noise realisations for every p, so the columns differ only by the variation.

Uses the library only: roadest.iso8608.profile + taper, vehicle.road_to_time,
vehicle.simulate, noise.add_noise, estimators.estimate_with_info, metrics.relative_error.

    .venv/bin/python experiments/what_works.py [--estimators wiener,kalman,ica,ica_oracle] [--samples 100]

An estimator may carry options, ``name[key=value;key=value]``, e.g.
``--estimators "ica[domain='frequency'],ica_oracle[channels=8;lag_s=0.1]"``.
"""

from __future__ import annotations

import argparse
import ast
import re
import sys
import time

import numpy as np

from roadest import estimators, iso8608, metrics, noise, vehicle

ROAD_CLASS = "C"
SPEED = 15.0  # m/s
DT = 1e-3  # s
LENGTH = 140.0  # m
DX = 0.05  # m
TAPER = 5.0  # m
MARGIN = 20.0  # m
SNR_DB = 9.5
VARIATIONS = (0.0, 20.0, 40.0, 60.0)  # percent


def parse_spec(spec: str) -> tuple[str, dict]:
    """``"name[key=value;...]"`` -> (name, options); values are Python literals or strings."""
    m = re.fullmatch(r"\s*([A-Za-z0-9_]+)\s*(?:\[(.*)\])?\s*", spec)
    if not m:
        raise ValueError(f"estimator spec must look like name or name[key=value;...], got {spec!r}")
    options = {}
    for item in filter(None, (m.group(2) or "").split(";")):
        key, _, value = item.partition("=")
        try:
            options[key.strip()] = ast.literal_eval(value.strip())
        except (ValueError, SyntaxError):
            options[key.strip()] = value.strip()
    return m.group(1), options


def run(specs: list[str], n_samples: int, seed: int, batch: int = 50) -> dict:
    """Errors (percent) and CPU cost (process time, batches of ``batch``) per estimator spec."""
    nominal = vehicle.PAPER_CAR
    ss = np.random.SeedSequence(seed)
    road_ss, car_ss, noise_ss = ss.spawn(3)
    profiles = iso8608.profile(
        ROAD_CLASS, LENGTH, DX, np.random.default_rng(road_ss), n_profiles=n_samples
    )
    road = vehicle.road_to_time(iso8608.taper(profiles, DX, TAPER), DX, SPEED, DT)
    u = np.random.default_rng(car_ss).uniform(-1.0, 1.0, size=(3, n_samples))
    parsed = {spec: parse_spec(spec) for spec in specs}
    out = {spec: {"error": {}, "flag": {}, "seconds": 0.0} for spec in specs}
    for p in VARIATIONS:
        car = nominal.replace(
            m1=nominal.m1 * (1 + p / 100 * u[0]),
            k1=nominal.k1 * (1 + p / 100 * u[1]),
            c1=nominal.c1 * (1 + p / 100 * u[2]),
        )
        resp = vehicle.simulate(car, road, DT).sensors()
        rngs = [
            np.random.default_rng(s) for s in noise_ss.spawn(len(resp))
        ]  # same noise for every p
        observed = {
            k: noise.add_noise(v, SNR_DB, r) for (k, v), r in zip(sorted(resp.items()), rngs)
        }
        for spec, (name, options) in parsed.items():
            est = estimators.get(name)
            errors, flags = [], []
            for lo in range(0, n_samples, batch):
                sl = slice(lo, lo + batch)
                obs = {
                    s: a[sl] for s, a in observed.items()
                }  # every recorded sensor; each uses what it needs
                truth = road[sl] if est.oracle else None
                t0 = time.process_time()
                road_est, info = estimators.estimate_with_info(
                    name, obs, DT, SPEED, nominal, truth, **options
                )
                out[spec]["seconds"] += time.process_time() - t0
                errors.append(
                    metrics.relative_error(road[sl], road_est, DT, SPEED, margin_m=MARGIN)
                )
                flags.append(info["flag"])
            out[spec]["error"][p] = np.concatenate(errors)
            out[spec]["flag"][p] = np.concatenate(flags)
    for spec in specs:
        out[spec]["ms_per_sample"] = 1e3 * out[spec]["seconds"] / (n_samples * len(VARIATIONS))
    return out


def table(results: dict, n_samples: int) -> str:
    """Markdown table: mean / max error per estimator and variation."""
    head = (
        "| estimator | "
        + " | ".join(f"{p:g} %: mean / max" for p in VARIATIONS)
        + " | flagged | CPU ms/sample |"
    )
    lines = [head, "|" + "---|" * (len(VARIATIONS) + 3)]
    for spec, r in results.items():
        label = (
            f"{spec} (ORACLE: uses the true road)"
            if estimators.is_oracle(parse_spec(spec)[0])
            else spec
        )
        cells = [f"{r['error'][p].mean():.1f} / {r['error'][p].max():.1f}" for p in VARIATIONS]
        flagged = sum(int(r["flag"][p].sum()) for p in VARIATIONS)
        lines.append(
            f"| {label} | "
            + " | ".join(cells)
            + f" | {flagged} of {n_samples * len(VARIATIONS)} | {r['ms_per_sample']:.1f} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--estimators",
        default="wiener,kalman,ica,ica_oracle",
        help="comma-separated registry names, each optionally name[key=value;...]",
    )
    parser.add_argument(
        "--samples", type=int, default=100, help="Monte Carlo samples per variation (default 100)"
    )
    parser.add_argument("--seed", type=int, default=2024, help="base seed (default 2024)")
    args = parser.parse_args(argv)
    specs = [n.strip() for n in re.split(r",(?![^\[]*\])", args.estimators) if n.strip()]
    for spec in specs:
        estimators.get(parse_spec(spec)[0])  # ValueError naming the known ones
    if args.samples < 1:
        parser.error("--samples must be >= 1")
    results = run(specs, args.samples, args.seed)
    print(
        f"Class {ROAD_CLASS}, {SPEED:g} m/s, {SNR_DB} dB on every sensor, m1, k1, c1 each uniform +-p % off nominal, "
        f"{args.samples} samples, {LENGTH:g} m runs; band-limited relative error (0.05 to 1 cycles/m, "
        f"central window, {MARGIN:g} m margins), percent.\n"
    )
    print(table(results, args.samples))
    return 0


if __name__ == "__main__":
    sys.exit(main())
