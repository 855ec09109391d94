"""The ``roadest`` command's timings (section 6): fresh processes running ``roadest
simulate``, ``estimate`` and ``iri`` on 700 m drives, as a pavement engineer runs them, and
``roadest calibrate`` on two 700 m half-car drives over a reference profile."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from .imports import child_cpu
from .settings import DX, ROOT

DRIVE_M = 700.0
"""Length of each timed drive, m."""
DRIVE_SPEED_KMH = 54.0
DRIVE_SEEDS = (1, 2)
"""Two drives (the same car over two class C roads): ``calibrate`` needs two."""


def _cli(args: Sequence[str]) -> list[str]:
    return [sys.executable, "-m", "roadest.cli", *args]


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(ROOT / "scripts")}


def time_command(args: Sequence[str], cwd: Path, repeats: int = 3) -> dict:
    """Median wall and CPU time (s, user + system of the process and its children) of
    ``repeats`` fresh runs of ``roadest <args>`` in ``cwd`` (its output discarded)."""
    walls, cpus = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        cpus.append(child_cpu(_cli(args), cwd=cwd, env=_env()))
        walls.append(time.perf_counter() - t0)
    cmd = " ".join(["roadest", *(Path(a).name if os.sep in a else a for a in args)])
    return {"command": cmd, "repeats": repeats, "wall_s": float(np.median(walls)),
            "cpu_s": float(np.median(cpus))}  # fmt: skip


def has_command(name: str) -> bool:
    """True if this checkout's ``roadest`` has the subcommand ``name``."""
    proc = subprocess.run(_cli([name, "--help"]), env=_env(), capture_output=True)
    return proc.returncode == 0


def make_drives(work: Path) -> list[Path]:
    """The timed drives (``roadest simulate``, one per seed of :data:`DRIVE_SEEDS`) and a
    measured profile for ``iri`` (class C, :data:`DRIVE_M` m, CSV) in ``work``."""
    from roadest import iso8608

    work.mkdir(parents=True, exist_ok=True)
    drives = []
    for seed in DRIVE_SEEDS:
        out = work / f"drive{seed}.csv"
        args = ["simulate", "--class", "C", "--speed-kmh", f"{DRIVE_SPEED_KMH:g}"]
        args += ["--length", f"{DRIVE_M:g}", "--seed", str(seed), "--out", str(out)]
        child_cpu(_cli(args), env=_env())
        drives.append(out)
    prof = iso8608.profile("C", DRIVE_M, DX, np.random.default_rng(DRIVE_SEEDS[0]))
    x = np.arange(prof.shape[-1]) * DX
    frame = pd.DataFrame({"distance_m": x, "elevation_m": prof.ravel()})
    frame.to_csv(work / "profile.csv", index=False)
    return drives


def bench_cli(work: Path, repeats: int = 3) -> dict:
    """Section 6: ``roadest simulate``, ``estimate`` and ``iri`` on :data:`DRIVE_M` m, and
    :func:`bench_calibrate`."""
    drives = make_drives(work)
    speed = ["--speed-kmh", f"{DRIVE_SPEED_KMH:g}"]  # the recordings have no speed column
    sim = ["simulate", "--class", "C", "--speed-kmh", f"{DRIVE_SPEED_KMH:g}", "--length"]
    sim += [f"{DRIVE_M:g}", "--seed", "3", "--out", str(work / "timed.csv")]
    rows = [
        time_command(sim, work, repeats),
        time_command(["estimate", str(drives[0]), *speed], work, repeats),
        time_command(["iri", str(work / "profile.csv")], work, repeats),
    ]
    return {"drive_m": DRIVE_M, "speed_kmh": DRIVE_SPEED_KMH, "commands": rows,
            "calibrate": bench_calibrate(work, drives, repeats)}  # fmt: skip


# ---- roadest calibrate ------------------------------------------------------------------

CAL_SPEEDS = (12.0, 18.0)
"""Speeds of the two calibration drives, m/s (a calibration is fitted across speeds)."""
CAL_RATE_HZ = 100.0
"""The calibration drives' logger rate, Hz (a phone's)."""
CAL_DT = 1e-3
"""Time step of the half-car simulation, s (recorded at :data:`CAL_RATE_HZ`)."""
CAL_START_M = 30.0
"""Where the front axle is at each drive's first row, m along the reference."""


def make_calibration_drives(work: Path) -> tuple[list[Path], Path]:
    """Two :data:`DRIVE_M` m drives of :data:`roadest.halfcar.SEDAN`'s phone (``a1``, gravity
    removed, a ``speed`` column), simulated with :func:`roadest.halfcar.simulate` at
    :data:`CAL_SPEEDS` and recorded at :data:`CAL_RATE_HZ`, over a class C reference profile
    written as CSV (``distance_m``, ``elevation_m``) long enough to hold them."""
    from roadest import halfcar, iso8608, logger_model

    work.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(DRIVE_SEEDS[0])
    length = CAL_START_M + DRIVE_M + 30.0
    prof = iso8608.taper(iso8608.profile("C", length, DX, rng), DX, 5.0)
    ref = work / "reference.csv"
    x = np.arange(prof.size) * DX
    pd.DataFrame({"distance_m": x, "elevation_m": prof}).to_csv(ref, index=False)
    drives = []
    for v in CAL_SPEEDS:
        t = np.arange(int(DRIVE_M / v / CAL_DT)) * CAL_DT
        res = halfcar.simulate(halfcar.SEDAN, prof, DX, CAL_START_M + v * t, CAL_DT)
        rec, dt = logger_model.record({"a1": res.phone}, CAL_DT, rate_hz=CAL_RATE_HZ)
        a1 = rec["a1"] + 0.02 * rng.standard_normal(rec["a1"].size)
        out = work / f"cal{v:g}.csv"
        pd.DataFrame({"time": np.arange(a1.size) * dt, "a1": a1, "speed": v}).to_csv(
            out, index=False
        )
        drives.append(out)
    return drives, ref


def calibrate_args(drives: Sequence[Path], reference: Path, out: Path) -> list[str]:
    """The command line of ``roadest calibrate`` on the calibration drives: a half-car fitted
    on the ``reference`` profile, written to ``out``."""
    return ["calibrate", *(str(d) for d in drives), "--reference", str(reference),
            "--out", str(out)]  # fmt: skip


def bench_calibrate(work: Path, drives: Sequence[Path] | None = None, repeats: int = 3) -> dict:
    """``roadest calibrate`` on two :data:`DRIVE_M` m drives (:func:`make_calibration_drives`;
    ``drives`` is not used: the timed estimate drives carry no reference profile)."""
    cal_drives, ref = make_calibration_drives(work / "calibrate")
    return time_command(calibrate_args(cal_drives, ref, work / "calibrate" / "cal.yaml"),
                        work, repeats)  # fmt: skip
