"""The ``roadest`` command's timings (section 6): fresh processes running ``roadest
simulate``, ``estimate`` and ``iri`` on 700 m drives, as a pavement engineer runs them, and a
separate place for ``roadest calibrate`` on two drives (timed once the command exists)."""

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
    :func:`bench_calibrate` (None until the command exists)."""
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
# The command is to come. Once it exists, calibrate_args gives its command line on the two
# drives (adjust it to the command's options) and section 6 shows its timing; until then
# the README says it was not timed.


def calibrate_args(drives: Sequence[Path]) -> list[str]:
    """The command line of ``roadest calibrate`` on the timed drives (recorded at
    :data:`DRIVE_SPEED_KMH`)."""
    return ["calibrate", *(str(d) for d in drives), "--speed-kmh", f"{DRIVE_SPEED_KMH:g}"]


def bench_calibrate(work: Path, drives: Sequence[Path], repeats: int = 3) -> dict | None:
    """``roadest calibrate`` on two :data:`DRIVE_M` m drives (:func:`time_command`), or None
    if this checkout's ``roadest`` has no ``calibrate`` command yet."""
    if not has_command("calibrate"):
        return None
    return time_command(calibrate_args(drives[:2]), work, repeats)
