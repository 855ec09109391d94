"""``roadest estimate``: estimate the road from a recording and report it per segment.

The recording is read by :func:`read_recording` (the one way in: a table reader chosen by
the file's suffix from :data:`TABLE_READERS`, then :func:`roadest.recording.condition`), the
road estimated and reported by :func:`roadest.drive.drive_report`; this module prints the
report and writes its files.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from .. import calibration, drive, estimators, recording
from ..units import SENSOR_UNITS
from . import _common as c
from ._common import CLIError

DEFAULT_ESTIMATOR = drive.DEFAULT_ESTIMATORS["wheel"]
"""The estimator ``estimate`` runs unless told otherwise: it identifies the vehicle (m1, k1, c1)."""


RECORDING_SUFFIXES = (".csv", ".txt", ".parquet", ".pq", ".zip")
"""Suffixes of a recording file :func:`roadest.logger_files.read_recording` reads (a folder too:
a phyphox or Sensor Logger export)."""
TIME_UNITS = ("s", "ms", "us", "ns")


def add_parser(sub) -> argparse.ArgumentParser:
    """Add the ``estimate`` command to the subparsers ``sub``."""
    e = sub.add_parser(
        "estimate",
        help="estimate the road from a recording",
        description="Estimate the road profile from a recording (CSV or Parquet: time in s, a1 in m/s^2, optionally a2 "
        "in m/s^2 and deflection in m; the speed as a speed (m/s) or speed_kmh column, as lat/lon positions, or as "
        f"--speed/--speed-kmh), then report Gd(n0), the ISO 8608 class and the IRI per segment, leaving out {recording.MARGIN_M:.0f} m "
        "at each end of every stretch between stops.",
    )
    e.add_argument(
        "recording",
        metavar="RECORDING",
        help="recording: .csv or .parquet, or a phone logger's export (phyphox, Sensor Logger) "
        "as a folder or .zip",
    )
    add_reader_args(e)
    c.add_speed_args(e, False, " (constant; only when the recording has no speed column)")
    e.add_argument(
        "--estimator",
        default=None,
        help="blind estimator (default: {}; known: {})".format(
            drive.DEFAULT_ESTIMATOR_TEXT,
            ", ".join(estimators.recording_names()),
        ),
    )
    e.add_argument(
        "--car",
        metavar="car.yaml",
        help="YAML with m1, m2 (kg), k1, k2 (N/m), c1 (N s/m) of the vehicle, optionally c2 (N s/m), damper_ratio, k3 (N/m^3), bump_stop_m (m), k_bump (N/m), lift_off (default: the paper's car)",
    )
    c.add_segment_args(e)
    e.add_argument(
        "--calibration",
        metavar="CAL.yaml",
        help="a calibration written by 'roadest calibrate': a half-car fitted on a reference road "
        "(the road is then its inversion; --estimator and --car are not used), or a gain on the IRI",
    )
    e.add_argument(
        "--sections",
        metavar="network.geojson",
        help="road network: a GeoJSON FeatureCollection of LineStrings, each with an 'id'; the drive "
        "is matched to it by its positions (lat/lon needed) and reported per section driven "
        "(--report then writes the sections)",
    )
    e.add_argument(
        "--out",
        metavar="profile.csv",
        help="write the estimated profile (distance_m, elevation_m, reported) to a .csv or .parquet file",
    )
    c.add_report_args(e, "save a plot of the profile and the IRI per segment (.png, .pdf or .svg)")
    e.set_defaults(func=run)
    return e


def add_reader_args(p: argparse.ArgumentParser) -> None:
    """``--time-unit``, ``--delimiter``, ``--decimal``: how to read a logger's file."""
    p.add_argument(
        "--time-unit",
        choices=TIME_UNITS,
        help="unit of the time column (default: from its header, else the one unit in which "
        "the median step gives 50 Hz to 2 kHz)",
    )
    p.add_argument(
        "--delimiter",
        metavar="C",
        help="field delimiter of a CSV: ',' ';' or 'tab' (default: detected)",
    )
    p.add_argument(
        "--decimal",
        choices=(".", ","),
        help="decimal mark of a CSV (default: detected)",
    )


def reader_options(args) -> dict:
    """The :func:`roadest.logger_files.read_recording` options of ``--time-unit`` etc."""
    delimiter = getattr(args, "delimiter", None)
    if delimiter is not None:
        delimiter = {"tab": "\t", "\\t": "\t"}.get(delimiter, delimiter)
        if delimiter not in (",", ";", "\t"):
            raise CLIError(f"--delimiter must be ',', ';' or 'tab', got {args.delimiter!r}")
    return {
        "time_unit": getattr(args, "time_unit", None),
        "delimiter": delimiter,
        "decimal": getattr(args, "decimal", None),
    }


def read_logged(path: str, **options):
    """Read a recording as its logger wrote it (:func:`roadest.logger_files.read_recording`).

    Returns
    -------
    table : pandas.DataFrame
        ``time`` (s), ``a1`` and what else the export holds, in roadest's units.
    read : roadest.logger_files.ReadReport
        What was read and how.
    """
    from .. import logger_files

    p = Path(path)
    if not p.exists():
        raise CLIError(f"recording {path} does not exist")
    if not p.is_dir() and p.suffix.lower() not in RECORDING_SUFFIXES:
        raise CLIError(
            f"recording {path} must be .csv, .parquet, a .zip or a folder of a phone logger's "
            f"export, got {p.suffix.lower() or 'no extension'}"
        )
    try:
        return logger_files.read_recording(p, **options)
    except ValueError as exc:  # logger_files.RecordingError: one line
        line = str(exc).strip().splitlines()[0]
        line = line.replace("(time_unit='s', 'ms', 'us' or 'ns')", "(--time-unit s, ms, us or ns)")
        raise CLIError(line) from None
    except OSError as exc:
        raise CLIError(f"cannot read recording {path}: {exc.strerror or exc}") from None


def read_recording(
    path: str, speed: float | None = None, flag: str = "--speed", **options
) -> tuple[recording.Recording, object]:
    """Read and condition a recording: the one way a recording comes in.

    Parameters
    ----------
    path : str
        A phone logger's export (phyphox, Sensor Logger: folder or zip), or a CSV/Parquet
        table (:func:`roadest.logger_files.read_recording`).
    speed : float, optional
        A constant speed, m/s, given on the command line as ``flag``.
    flag : str
        The option that gave ``speed`` (for the message when the file has a speed column).
    **options
        ``time_unit``, ``delimiter``, ``decimal`` for the reader.

    Returns
    -------
    roadest.recording.Recording
    roadest.logger_files.ReadReport
    """
    df, read = read_logged(path, **options)
    speed_cols = [col for col in recording.SPEED_COLUMNS if col in [str(n) for n in df.columns]]
    if speed is not None and speed_cols:
        written = [h for h, target in read.columns if target in speed_cols] or speed_cols
        raise CLIError(
            f"{flag} was given, but {path} has a '{written[0]}' column: give "
            f"the speed one way only (drop {flag} to use the column)"
        )
    try:
        return recording.condition(df, speed=speed, label=path), read
    except ValueError as exc:
        raise CLIError(str(exc)) from None


def _say_recording(quiet: bool, rec: recording.Recording) -> None:
    """What was read: rows, rate, duration, length, speed, sensors and offsets; notes."""
    g = rec.grid
    v_top = float(np.max(rec.speed))
    if rec.speed_source == "constant":
        speed_txt = f"speed {v_top:.4g} m/s (constant)"
    else:
        where = (
            "lat/lon positions"
            if rec.speed_source == "positions"
            else f"'{rec.speed_source.split()[-1]}'"
        )
        speed_txt = f"speed {np.min(rec.speed):.3g} to {v_top:.3g} m/s (from {where})"
    offsets = ", ".join(f"{s} {o:.4g} {SENSOR_UNITS[s]}" for s, o in rec.offsets.items())
    c.say(
        quiet,
        f"  {rec.rows} rows, {g.rate_hz:.4g} Hz, {(g.n - 1) * g.dt:.1f} s, {rec.distance[-1]:.1f} m; {speed_txt}; "
        f"sensors {', '.join(rec.sensors)} (offsets removed: {offsets})",
    )
    for note in drive.recording_notes(rec):
        c.say(quiet, f"  note: {note}")


def read_calibration(path: str | None):
    """The calibration of ``roadest calibrate``'s file: a
    :class:`roadest.calibration.Calibration` (a fitted half-car) or a
    :class:`roadest.calibration.IriGain`; None without a file."""
    if path is None:
        return None
    data = c.read_yaml(path, "calibration file")
    if not isinstance(data, dict):
        raise CLIError(f"calibration file {path} must be a mapping written by roadest calibrate")
    try:
        if data.get("kind") == "iri_gain":
            return calibration.IriGain.from_dict(data)
        return calibration.Calibration.from_dict(data)
    except (ValueError, TypeError) as exc:
        first = str(exc).strip().splitlines()[0]
        raise CLIError(
            f"calibration file {path}: {first} (write it with roadest calibrate)"
        ) from None


def read_network(path: str | None):
    """The sections of a network file (:func:`roadest.sections.read_sections`), or None."""
    if path is None:
        return None
    from .. import sections

    if not Path(path).is_file():
        raise CLIError(f"--sections {path} does not exist")
    try:
        return sections.read_sections(path)
    except ValueError as exc:
        raise CLIError(str(exc)) from None


def _checked_estimator(name: str):
    """The blind estimator called ``name``; :class:`CLIError` naming the known ones."""
    try:
        return drive.blind_estimator(name)
    except ValueError as exc:
        raise CLIError(str(exc)) from None


def est_name_is(name: str, wanted: str) -> bool:
    """Whether the estimator called ``name`` is the registered ``wanted``."""
    try:
        return estimators.get(name).name == wanted
    except ValueError:
        return False


def mass_text(info, car, car_prior: dict) -> str | None:
    """What ``adaptive`` did with a stated mass (the car file's ``m1_uncertainty_pct``): held
    at it or identified against it, with the evidence; None without a stated mass (or where
    a physical bound decided, which :func:`roadest.drive.bound_text` says)."""
    if "m1" not in car_prior or "m1_source" not in info:
        return None
    source = drive.info_text(info, "m1_source")

    def first(key):
        return float(np.asarray(info[key]).ravel()[0])

    m1, weight = first("m1"), first("likelihood_weight")
    z, ratio = first("m1_conflict"), first("m1_information_ratio")
    stated = f"the stated {float(car.m1):.4g} kg +-{100 * car_prior['m1']:g} %"
    why = (
        f"the recording's m1, its likelihood weighted {weight:.2g} for how far the road "
        f"departs from its spectral model, is {z:.2g} standard deviations from the statement; "
        f"its information {ratio:.2g} times the statement's"
    )
    if source == "stated":
        return f"m1 held at {stated}: {m1:.4g} kg ({why})"
    if source == "identified":
        return f"m1 identified against {stated}: {m1:.4g} kg ({why})"
    return None


def _say_stretches(quiet: bool, estimates, skipped, stops, car, car_prior=None) -> None:
    """Each stretch estimated (with what was identified), left out, and each stop."""
    for e in estimates:
        st, ident = e.stretch, drive.identified(e.info)
        c.say(
            quiet,
            f"  {st.start_m:.1f} to {st.end_m:.1f} m (t = {st.start_s:.2f} to {st.end_s:.2f} s, mean "
            f"{st.mean_speed:.3g} m/s, band speed {e.band_speed:.3g} m/s)"
            + (f": identified {c.identified_text(ident)}" if ident else "")
            + (
                " -- flagged by the estimator (not converged or implausible)"
                if drive.is_flagged(e)
                else ""
            ),
        )
        held = drive.bound_text(e.info, car)
        if held:
            c.say(quiet, f"    {held}")
        mass = mass_text(e.info, car, car_prior or {})
        if mass:
            c.say(quiet, f"    {mass}")
    for st in skipped:
        c.say(quiet, f"  left out {st.start_m:.1f} to {st.end_m:.1f} m: {st.reason}")
    for stop in stops:
        c.say(
            quiet,
            f"  left out a stop (below {recording.MIN_SPEED:g} m/s) at {stop['at_m']:.1f} m, t = "
            f"{stop['start_s']:.2f} to {stop['end_s']:.2f} s",
        )


def _write_outputs(args, report: drive.DriveReport, quiet: bool) -> None:
    """The files asked for: the profile (--out), the segments (--report), the plot (--plot)."""
    if args.out:
        cols = report.profile_columns()
        c.write_table(args.out, cols, report.profile_metadata())
        n = cols["distance_m"].size
        c.say(
            quiet, f"wrote the estimated profile ({n} points every {report.dx:g} m) to {args.out}"
        )
    if args.report and report.sections is not None:
        c.write_sections(args.report, report)
        c.say(quiet, f"wrote {len(report.sections)} section(s) to {args.report}")
    elif args.report:
        c.write_report(args.report, report)
        c.say(quiet, f"wrote {len(report.segments)} segment(s) to {args.report}")
    if args.plot:
        from ..report import plots

        title = f"{report.estimator} from {Path(args.recording).name}"
        fig = plots.drive_figure(
            report.estimates, report.segments, report.summary, title, report.dx
        )
        c.save_plot(fig, args.plot)
        c.say(quiet, f"wrote the plot to {args.plot}")


def _print_report(args, report: drive.DriveReport) -> None:
    n = len(report.estimates)
    whole = n == 1 and not report.stops and not report.skipped
    print(
        f"Road estimated by {report.estimator!r} from {args.recording}: {report.summary['length_m']:.1f} m reported "
        f"({recording.MARGIN_M:.0f} m left out at each end of "
        + ("the run" if whole else f"each of {n} stretch{'es' if n > 1 else ''} between stops")
        + ")"
    )
    print("  " + c.calibration_text(report.calibration))
    c.print_summary(report.summary)
    c.print_segments(report.segments, args)
    if report.sections is not None:
        c.print_sections(report.sections, args.sections)


def run(args) -> int:
    """Run ``roadest estimate`` on parsed arguments; returns the exit status."""
    quiet = args.json
    c.check_outputs(args)
    c.segment_m(args)
    speed = c.speed_of(args)
    car, car_label, car_prior = c.read_car(args.car)
    if args.estimator is not None:
        _checked_estimator(args.estimator)
    network = read_network(args.sections)
    calib = read_calibration(args.calibration)
    c.say(quiet, f"reading {args.recording} ...")
    rec, read = read_recording(args.recording, speed, c.speed_flag(args), **reader_options(args))
    for line in read.lines():
        c.say(quiet, f"  {line}")
    est = _checked_estimator(args.estimator or drive.default_estimator(rec.sensors))
    options = drive.confined_options(est.name, rec.sensors)
    if car_prior and est.name == "adaptive":
        options["car_prior"] = car_prior
    elif car_prior:
        c.say(
            quiet,
            f"note: {', '.join(c.CAR_PRIOR_FIELDS)} of {args.car} are used by 'adaptive' only; "
            f"{est.name!r} takes the car as given",
        )
    try:
        if calib is None or isinstance(calib, calibration.IriGain):
            drive.check_sensors(est, rec, args.recording)
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    if network is not None and rec.fixes is None:
        raise CLIError(
            f"--sections {args.sections}: the drive is matched to the sections by its positions, and "
            f"{args.recording} has none (record lat and lon, e.g. a logger's location)"
        )
    if c.is_geojson(args.report) and rec.fixes is None:
        raise CLIError(
            f"--report {args.report}: GeoJSON needs positions, and {args.recording} has no 'lat' and 'lon' columns "
            "(write --report segments.csv instead)"
        )
    _say_recording(quiet, rec)
    if calib is not None and not isinstance(calib, calibration.IriGain):
        c.say(
            quiet,
            f"estimating the road with the calibrated half-car of {args.calibration}, stretch by stretch ...",
        )
    else:
        c.say(
            quiet, f"estimating the road with {est.name!r} on {car_label}, stretch by stretch ..."
        )
        for note in drive.car_notes(est.name, rec.sensors):
            c.say(quiet, f"  note: {note}")
    try:
        report = drive.drive_report(
            rec,
            est.name,
            car,
            args.segment,
            args.segment_unit,
            label=args.recording,
            read=read.as_dict(),
            sections=network,
            calibration=calib,
            calibration_file=args.calibration,
            **options,
        )
    except drive.NothingEstimated as exc:
        _say_stretches(quiet, (), exc.skipped, exc.stops, car)
        raise CLIError(str(exc)) from None
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    _say_stretches(quiet, report.estimates, report.skipped, report.stops, car, car_prior)
    _write_outputs(args, report, quiet)
    if args.json:
        print(report.to_json())
    else:
        _print_report(args, report)
    return 0
