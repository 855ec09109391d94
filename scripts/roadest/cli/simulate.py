"""``roadest simulate``: a recording of the paper's quarter-car (or ``--car``) over a random
ISO 8608 road, or a measured profile, at a constant speed, with the true road beside it.

The simulation itself (the car's response, the logger, the noise) is the study's chain
(:mod:`roadest.study.simulation`, through :func:`simulate_recording`); this module checks
the options, builds the road, writes the file and prints what the estimate should find.
"""

from __future__ import annotations

import argparse
import math
import secrets
from dataclasses import dataclass

import numpy as np

from .. import config, iso8608, recording, vehicle
from ..study import conditions, simulation
from ..units import BAND, KMH, SENSOR_UNITS
from . import _common as c
from ._common import CLIError

SIM_DX = 0.05
"""Spatial spacing of simulated roads, m (as the study's dx_m)."""
SIM_TAPER_M = 5.0
"""Half-cosine taper at the start of simulated roads, m (as the study's taper_m)."""
SIM_DT = 1e-3
"""Default time step of simulated recordings, s."""


def add_parser(sub) -> argparse.ArgumentParser:
    """Add the ``simulate`` command to the subparsers ``sub``."""
    s = sub.add_parser(
        "simulate",
        help="simulate a recording over a random ISO 8608 road",
        description="Simulate a recording in the format 'estimate' reads, with the true road beside it (true_elevation_m).",
    )
    s.add_argument(
        "--class", dest="road_class", metavar="C", help="ISO 8608 road class, A to H (or --profile)"
    )
    s.add_argument(
        "--waviness",
        type=float,
        metavar="W",
        help="ISO 8608 waviness w of the road's PSD (n/n0)^-w, 1 to 4 (default: 2, the paper's)",
    )
    s.add_argument(
        "--events",
        metavar="events.yaml",
        help="potholes, humps, joints on the road: a YAML list of events (kind, at_m, ...; config/README.md)",
    )
    s.add_argument(
        "--profile",
        metavar="PROFILE",
        help="drive a measured profile (CSV distance_m, elevation_m, or ERD; grade removed) instead of --class",
    )
    s.add_argument(
        "--rate",
        type=float,
        metavar="HZ",
        help="record with a logger at this rate (anti-alias filter, then sampled; default: every --dt step)",
    )
    c.add_speed_args(s, True)
    s.add_argument("--length", type=float, required=True, metavar="L", help="road length, m")
    s.add_argument(
        "--sensors",
        default="a1,a2,deflection",
        help="comma-separated sensors to record (default: a1,a2,deflection)",
    )
    s.add_argument(
        "--snr-db",
        type=float,
        default=9.5,
        metavar="DB",
        help="signal-to-noise ratio of each sensor, dB; inf for none (default: 9.5)",
    )
    s.add_argument(
        "--seed", type=int, metavar="N", help="random seed (default: a fresh one, printed)"
    )
    s.add_argument(
        "--car",
        metavar="car.yaml",
        help="vehicle YAML as for 'estimate', optionally with c2, damper_ratio, k3, bump_stop_m, k_bump, lift_off (default: the paper's car)",
    )
    s.add_argument(
        "--dt", type=float, default=SIM_DT, metavar="S", help=f"time step, s (default: {SIM_DT})"
    )
    s.add_argument(
        "--out", required=True, metavar="recording.csv", help="output file, .csv or .parquet"
    )
    s.set_defaults(func=run)
    return s


def load_events(path: str) -> dict:
    """A road-features file for ``simulate --events``: YAML (or JSON) holding a list of
    events, or a mapping with ``events``, ``event_rates`` and ``envelope_m`` (the ``road``
    part of a realism condition; see config/README.md and :mod:`roadest.features`)."""
    data = c.read_yaml(path, "events file")
    spec = {"events": data} if isinstance(data, list) else data
    allowed = ("events", "event_rates", "envelope_m")
    if not isinstance(spec, dict) or not spec or set(spec) - set(allowed):
        raise CLIError(
            f"events file {path} must hold a list of events, or a mapping with {', '.join(allowed)}"
        )
    return spec


@dataclass(frozen=True)
class Settings:
    """The checked options of one simulation (SI units)."""

    speed: float
    sensors: list[str]
    snr: float
    car: vehicle.QuarterCar
    car_label: str
    dt: float
    road_spec: dict
    recorder_spec: dict


def _check_road_options(args) -> dict:
    """The road part of a realism condition from --waviness, --events, --profile."""
    road_spec: dict = {}
    if args.waviness is not None:
        if args.profile is not None:
            raise CLIError("--waviness shapes an ISO 8608 road; a --profile has its own")
        try:
            road_spec["waviness"] = iso8608.check_waviness(args.waviness)
        except ValueError as exc:
            raise CLIError(f"--waviness: {exc}") from None
    if args.events is not None:
        road_spec.update(load_events(args.events))
    if args.profile is not None:
        road_spec.update(profile=args.profile, profile_scale="none")
    return road_spec


def check_settings(args) -> Settings:
    """Check every option before any work (CLIError naming the first bad one)."""
    c.check_output_suffix(args.out, (".csv", ".parquet"), "--out")
    speed = c.speed_of(args)
    if speed is None:
        raise CLIError("simulate needs the speed: --speed (m/s) or --speed-kmh (km/h)")
    if (args.road_class is None) == (args.profile is None):
        raise CLIError(
            "give the road: --class C (an ISO 8608 road) or --profile FILE (a measured one)"
        )
    if not (math.isfinite(args.length) and args.length > 0):
        raise CLIError(f"--length must be a finite number > 0 m, got {args.length:g}")
    if args.length < 2 * SIM_DX:
        raise CLIError(f"--length must be at least {2 * SIM_DX} m, got {args.length:g}")
    sensors = [s.strip() for s in args.sensors.split(",") if s.strip()]
    sensors = list(c.checked(config.check_sensors, sensors, "--sensors"))
    snr = c.checked(config.check_snr_db, args.snr_db, "--snr-db")
    car, car_label = c.load_car(args.car)
    dt = c.checked(config.check_dt, args.dt, [car], "--dt", "this car")
    road_spec = _check_road_options(args)
    if args.rate is not None:
        need = 2 * BAND[1] * speed
        if not (math.isfinite(args.rate) and need <= args.rate <= 1 / dt):
            raise CLIError(
                f"--rate must be in [{need:.3g}, {1 / dt:g}] Hz: at least twice the band's upper"
                f" frequency ({BAND[1]} cycles/m at {speed:.4g} m/s) and at most 1/--dt, got {args.rate:g}"
            )
    recorder_spec = {} if args.rate is None else {"rate_hz": args.rate}
    return Settings(speed, sensors, snr, car, car_label, dt, road_spec, recorder_spec)


def _describe_road(args, road_spec: dict) -> tuple[np.ndarray | None, str, str]:
    """The measured profile (or None), the road class used, and the road's description."""
    measured, road_class = None, "C"
    if args.profile is not None:
        try:
            measured = conditions.measured_profile(args.profile, SIM_DX)
        except ValueError as exc:
            raise CLIError(str(exc)) from None
        have = (measured.size - 1) * SIM_DX
        if args.length > have:
            raise CLIError(
                f"--length {args.length:g} m is longer than the profile ({have:.1f} m after resampling)"
            )
        what = f"the measured profile {args.profile} (grade removed), {args.length:g} m from a random start"
    else:
        road_class = args.road_class.upper()
        if road_class not in iso8608.GD_N0:
            raise CLIError(
                f"--class must be one of {', '.join(iso8608.CLASSES)}, got {args.road_class!r}"
            )
        w = road_spec.get("waviness", iso8608.WAVINESS)
        what = (
            f"an ISO 8608 class {road_class} road, {args.length:g} m, Gd(n0) ="
            f" {iso8608.GD_N0[road_class] * 1e6:g}e-6 m^3"
            + ("" if w == iso8608.WAVINESS else f", waviness {w:g}")
        )
    if road_spec.get("events") or road_spec.get("event_rates"):
        what += ", with the events of " + args.events
    return measured, road_class, what


def simulate_recording(
    profile: np.ndarray, s: Settings, rng: np.random.Generator
) -> tuple[dict[str, np.ndarray], float]:
    """The study's simulation chain (:mod:`roadest.study.simulation`) for one run: the car
    driven over the road, the logger, the sensors' noise (every sensor's from ``rng``, in
    ``s.sensors``' order), and the true road on the recorded grid.

    Parameters
    ----------
    profile : ndarray
        The road on the grid ``x = i SIM_DX``, m.
    s : Settings
        Car, speed (m/s), step (s), sensors, SNR (dB), recorder.
    rng : numpy.random.Generator
        For the noise.

    Returns
    -------
    columns : dict
        ``time`` (s), each sensor (its unit, with noise), ``true_elevation_m`` (m).
    dt : float
        The recording's time step, s.
    """
    clean = simulation.drive(s.car, profile, SIM_DX, s.speed, s.dt, s.sensors)
    signals, dt_rec = simulation.record(clean, s.dt, s.recorder_spec, s.snr, lambda *_: rng)
    n = next(iter(signals.values())).size
    columns = {"time": np.arange(n) * dt_rec, **signals}
    road = conditions.recorded_road(profile, SIM_DX, s.speed, s.dt, dt_rec)
    columns["true_elevation_m"] = road
    return columns, dt_rec


def _print_truth(profile: np.ndarray, length: float) -> None:
    """The true road over the stretch ``roadest estimate`` reports (or why there is none)."""
    if length < recording.MIN_STRETCH_M:
        print(
            f"note: 'roadest estimate' needs at least {recording.MIN_STRETCH_M:.0f} m of road; this recording has {length:.1f} m"
        )
        return
    k0, k1 = recording.grid_range(0.0, length, recording.DX_M, recording.MARGIN_M)
    x = np.arange(k0, k1) * recording.DX_M
    piece = recording.Piece(
        k0 * recording.DX_M, np.interp(x, np.arange(profile.size) * SIM_DX, profile)
    )
    truth = recording.summarise([piece], recording.DX_M)
    print(
        f"true road over the stretch 'roadest estimate' reports ({x[0]:.1f} to {x[-1]:.1f} m): "
        f"Gd(n0) = {truth['gd_n0'] * 1e6:.4g}e-6 m^3, class {truth['iso_class']}, IRI = {truth['iri_m_per_km']:.2f} m/km"
    )


def run(args) -> int:
    """Run ``roadest simulate`` on parsed arguments; returns the exit status."""
    s = check_settings(args)
    seed = args.seed if args.seed is not None else secrets.randbits(32)
    rng = np.random.default_rng(seed)
    measured, road_class, what = _describe_road(args, s.road_spec)
    c.say(False, f"simulating {what}, seed {seed} ...")
    try:
        profile = conditions.road(
            s.road_spec,
            road_class,
            args.length,
            SIM_DX,
            rng,
            taper_m=SIM_TAPER_M,
            measured=measured,
            events_rng=rng,
        )
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    steps = vehicle.time_steps((profile.size - 1) * SIM_DX / s.speed, s.dt)
    c.say(
        False,
        f"driving {s.car_label} over it at {s.speed:.4g} m/s ({s.speed / KMH:.4g} km/h), dt = {s.dt * 1e3:g} ms: {steps} samples ...",
    )
    columns, dt_rec = simulate_recording(profile, s, rng)
    if s.recorder_spec:
        c.say(
            False,
            f"recording at {args.rate:g} Hz (anti-alias: 4th-order Butterworth at 0.4 x rate, zero phase): {columns['time'].size} samples ...",
        )
    meta = {
        **({} if args.road_class is None else {"road_class": args.road_class.upper()}),
        "road": what,
        "speed_m_s": repr(s.speed),
        "snr_db": repr(s.snr),
        "seed": str(seed),
        "dt_s": repr(dt_rec),
    }
    c.write_table(args.out, columns, meta)
    noise_txt = (
        "no noise"
        if s.snr == math.inf
        else f"white noise at {s.snr:g} dB SNR (against each signal's own power)"
    )
    units = ", ".join(f"{k} ({SENSOR_UNITS[k]})" for k in s.sensors)
    print(f"wrote {args.out}: time (s), {units} with {noise_txt}, true_elevation_m (m)")
    _print_truth(profile, (columns["true_elevation_m"].size - 1) * s.speed * dt_rec)
    return 0
