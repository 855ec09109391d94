"""How far to trust ``roadest estimate``: docs/cli.md's table, reproduced.

Simulated class C roads (600 m at 15 m/s), recorded at 1 kHz or by a 100 Hz logger (its
anti-alias filter), with a1 alone (a phone) or a1, a2 and the deflection, 9.5 dB on every
sensor and gravity in a1; each recording read and estimated as the command does
(the study's chain, :mod:`roadest.study.simulation`; :func:`roadest.recording.condition`, :func:`roadest.drive.drive_report` with the default
estimator's options). Error: mean / worst |IRI error| per full 100 m segment against the
true profile's IRI over the same segments (flagged segments counted, and said). "Car off": the true car has m1 40 % heavier, k1
40 % softer and c1 40 % stiffer than the nominal the estimators are given.

Usage: ``python experiments/how_far.py [--roads N]`` (prints a Markdown table).
"""

from __future__ import annotations

import argparse

import numpy as np
import pandas as pd

from roadest import drive, iri, iso8608, recording, vehicle
from roadest.study import simulation

DX, DT, SPEED, LENGTH = 0.05, 1e-3, 15.0, 600.0
OFF = vehicle.PAPER_CAR.replace(
    m1=1.4 * vehicle.PAPER_CAR.m1, k1=0.6 * vehicle.PAPER_CAR.k1, c1=1.4 * vehicle.PAPER_CAR.c1
)
RECORDINGS = {
    "1 kHz, a1": (None, ("a1",)),
    "1 kHz, a1, a2, deflection": (None, ("a1", "a2", "deflection")),
    "100 Hz, a1 (a phone)": (100.0, ("a1",)),
    "100 Hz, a1, a2, deflection": (100.0, ("a1", "a2", "deflection")),
}


def recording_of(seed: int, car, rate_hz, sensors) -> tuple[pd.DataFrame, np.ndarray]:
    """A recording's table and the true profile (the same road for every car and logger)."""
    rng = np.random.default_rng(seed)
    profile = iso8608.taper(iso8608.profile("C", LENGTH, DX, rng), DX, 5.0)
    clean = simulation.drive(car, profile, DX, SPEED, DT, sensors)
    spec = {} if rate_hz is None else {"rate_hz": rate_hz}
    noise_rng = np.random.default_rng(1000 + seed)
    rec, dt = simulation.record(clean, DT, spec, 9.5, lambda *_: noise_rng)
    df = pd.DataFrame({"time": np.arange(next(iter(rec.values())).size) * dt, **rec})
    df["a1"] += vehicle.G
    return df, profile


def segment_errors(
    df: pd.DataFrame, profile: np.ndarray, estimator: str | None
) -> tuple[np.ndarray, int]:
    """|IRI error| per full 100 m segment, %, of the command's estimate (nominal car), flagged
    segments included, and how many were flagged (``adaptive`` flags a stretch whose car
    search ended on a physical bound: its road is then the nominal car's)."""
    rec = recording.condition(df, speed=SPEED)
    name = estimator or drive.default_estimator(rec.sensors)
    report = drive.drive_report(
        rec, name, vehicle.PAPER_CAR, **drive.confined_options(name, rec.sensors)
    )
    segs = [s for s in report.segments if s["covered_m"] >= report.segment_m - 1e-6]
    k0 = int(round(report.segments[0]["start_m"] / DX))
    _, truth = iri.iri_segments(profile[k0:], DX, report.segment_m)
    est = np.array([s["iri_m_per_km"] for s in segs])
    return 100 * np.abs(est / truth[: len(segs)] - 1), sum(bool(s["flag"]) for s in segs)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--roads", type=int, default=4)
    args = parser.parse_args()
    columns = {
        "default": (None, vehicle.PAPER_CAR),
        "`wiener`, right car": ("wiener", vehicle.PAPER_CAR),
        "`wiener`, car off": ("wiener", OFF),
        "`adaptive`, car off": ("adaptive", OFF),
    }
    print("| recording | default estimator | " + " | ".join(list(columns)[1:]) + " |")
    print("|---" * (len(columns) + 1) + "|")
    for label, (rate, sensors) in RECORDINGS.items():
        cells = []
        for estimator, car in columns.values():
            runs = [
                segment_errors(*recording_of(seed, car, rate, sensors), estimator)
                for seed in range(1, args.roads + 1)
            ]
            e = np.concatenate([r[0] for r in runs])
            flagged = sum(r[1] for r in runs)
            note = f" ({flagged} of {e.size} flagged)" if flagged else ""
            cells.append(f"{e.mean():.1f} / {e.max():.1f} %{note}")
        name = drive.default_estimator(sensors)
        print(f"| {label} | {cells[0]} (`{name}`) | " + " | ".join(cells[1:]) + " |")


if __name__ == "__main__":
    main()
