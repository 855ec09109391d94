"""What the ``roadest`` commands share: the error type and parser, common options, input
files (YAML, the car), atomic output files, and the printed report."""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import sys
from collections.abc import Iterator
from pathlib import Path

from .. import artifact_files as rio
from .. import config, drive, iso8608, recording, vehicle
from ..units import BAND, KMH

PROFILE_SUFFIXES = (".csv", ".parquet")
REPORT_SUFFIXES = (".csv", ".parquet", ".geojson")
PLOT_SUFFIXES = (".png", ".pdf", ".svg")


class CLIError(Exception):
    """A user-facing error: printed as one line, exit status 1."""


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors in the roadest style (exit status 2)."""

    def error(self, message):  # noqa: D102
        self.exit(2, f"{self.prog}: error: {message}\n")


def say(quiet: bool, *parts) -> None:
    """Progress on stderr (unless ``quiet``)."""
    if not quiet:
        print(*parts, file=sys.stderr, flush=True)


def checked(check, *args, **kwargs):
    """A check of :mod:`roadest.config` (shared with the workflow), its error as a CLIError."""
    try:
        return check(*args, **kwargs)
    except config.ConfigError as exc:
        raise CLIError(str(exc)) from None


# ----------------------------------------------------------------------------- options


def add_speed_args(p: argparse.ArgumentParser, required: bool, help_extra: str = "") -> None:
    """``--speed`` (m/s) or ``--speed-kmh`` (km/h), one of them."""
    g = p.add_mutually_exclusive_group(required=required)
    g.add_argument("--speed", type=float, metavar="V", help=f"vehicle speed, m/s{help_extra}")
    g.add_argument("--speed-kmh", type=float, metavar="V", help=f"vehicle speed, km/h{help_extra}")


def speed_of(args) -> float | None:
    """The constant speed of ``--speed``/``--speed-kmh`` in m/s, or None when neither is given."""
    if args.speed is not None:
        return checked(config.check_speed, args.speed, "--speed", "m/s")
    if args.speed_kmh is not None:
        return checked(config.check_speed, args.speed_kmh, "--speed-kmh", "km/h") * KMH
    return None


def speed_flag(args) -> str:
    """The speed option given (for messages)."""
    return "--speed" if args.speed is not None else "--speed-kmh"


def add_segment_args(p: argparse.ArgumentParser) -> None:
    """``--segment`` and ``--segment-unit``."""
    p.add_argument(
        "--segment",
        type=float,
        default=recording.SEGMENT_M,
        metavar="L",
        help=f"segment length in --segment-unit (default: {recording.SEGMENT_M:g})",
    )
    p.add_argument(
        "--segment-unit",
        default="m",
        metavar="UNIT",
        help="m or mi (e.g. --segment 0.1 --segment-unit mi for 0.1-mile lots; default: m)",
    )


def segment_m(args) -> float:
    """The segment length of ``--segment``/``--segment-unit`` in m (CLIError if bad)."""
    try:
        return recording.segment_length(args.segment, args.segment_unit)
    except ValueError as exc:
        raise CLIError(f"--segment-unit/--segment: {exc}") from None


def add_report_args(p: argparse.ArgumentParser, plot_help: str) -> None:
    """``--report``, ``--plot`` and ``--json``."""
    p.add_argument(
        "--report",
        metavar="segments.csv",
        help="write the segment report (.csv, .parquet, or .geojson: one LineString per segment, needs lat/lon)",
    )
    p.add_argument("--plot", metavar="plot.png", help=plot_help)
    p.add_argument(
        "--json",
        action="store_true",
        help="print one JSON object (the whole report, segments included) and nothing else",
    )


def check_output_suffix(path: str | None, allowed: tuple[str, ...], what: str) -> None:
    """CLIError unless ``path`` is None or ends in one of ``allowed``."""
    if path is not None and Path(path).suffix.lower() not in allowed:
        raise CLIError(f"{what} {path} must end in {', '.join(allowed[:-1])} or {allowed[-1]}")


def check_outputs(args) -> None:
    """Check every output name before any work (nothing is written on an error)."""
    out = getattr(args, "out", None)
    if out is not None and Path(out).suffix.lower() == ".geojson":
        raise CLIError(
            f"--out writes the estimated profile (.csv or .parquet); write the segment report as "
            f"GeoJSON with --report {out}"
        )
    check_output_suffix(out, PROFILE_SUFFIXES, "--out")
    check_output_suffix(args.report, REPORT_SUFFIXES, "--report")
    check_output_suffix(args.plot, PLOT_SUFFIXES, "--plot")
    for name in (out, args.report, args.plot):
        if name is not None and not Path(name).absolute().parent.is_dir():
            raise CLIError(f"output directory {Path(name).parent} does not exist")


def is_geojson(path: str | None) -> bool:
    """Whether an output name asks for GeoJSON."""
    return path is not None and Path(path).suffix.lower() == ".geojson"


# ----------------------------------------------------------------------------- input files


def read_yaml(path: str, what: str):
    """The YAML document of ``path`` (:func:`roadest.config.read_yaml`; CLIError naming
    ``what`` if the file is missing or not YAML)."""
    if not Path(path).is_file():
        raise CLIError(f"{what} {path} does not exist")
    try:
        return config.read_yaml(path, mapping=False)
    except config.ConfigError as exc:
        raise CLIError(f"{what} {exc}") from None
    except UnicodeDecodeError as exc:  # a binary file
        raise CLIError(f"{what} {path}: not valid YAML ({exc.reason})") from None


CAR_PRIOR_FIELDS = ("m1_uncertainty_pct", "k1_uncertainty_pct", "c1_uncertainty_pct")
"""Keys of a car file that say how well the user knows m1, k1, c1 (%, one standard deviation):
the ``adaptive`` estimator's car prior (:func:`roadest.estimators.adaptive.prior_from_car_fields`)."""


def read_car(path: str | None) -> tuple[vehicle.QuarterCar, str, dict]:
    """Read a quarter-car YAML (keys m1, m2, k1, k2, c1, SI units, and optionally the real
    car's c2, damper_ratio, k3, bump_stop_m, k_bump, lift_off; checked by
    :func:`roadest.config.check_car`; and :data:`CAR_PRIOR_FIELDS`); None gives the paper's car.

    Returns
    -------
    car : QuarterCar
    label : str
        For the human output.
    car_prior : dict
        ``adaptive``'s ``car_prior`` (relative uncertainties of m1, k1, c1; empty when the
        file gives none).
    """
    from ..estimators import adaptive

    if path is None:
        return vehicle.PAPER_CAR, "the paper's car (Table 1)", {}
    data = read_yaml(path, "car file")
    if isinstance(data, dict):
        known = {k: data.pop(k) for k in CAR_PRIOR_FIELDS if k in data}
    else:
        known = {}
    try:
        prior = adaptive.prior_from_car_fields(known)
    except ValueError as exc:
        raise CLIError(f"car file {path}: {exc}") from None
    car = checked(config.check_car, data, f"car file {path}", optional=True)
    shown = ", ".join(
        f"{f} = {data[f]}" if f == "lift_off" else f"{f} = {data[f]:g}"
        for f in vehicle.ALL_FIELDS
        if f in data
    )
    if prior:
        shown += "; known to within " + ", ".join(f"{k} {100 * v:g} %" for k, v in prior.items())
    return car, f"{path} ({shown})", prior


def load_car(path: str | None) -> tuple[vehicle.QuarterCar, str]:
    """The car and its label of :func:`read_car` (its uncertainty keys read, not returned)."""
    car, label, _ = read_car(path)
    return car, label


# ----------------------------------------------------------------------------- output files


@contextlib.contextmanager
def writing(path: str) -> Iterator[str]:
    """:func:`roadest.artifact_files.atomic_path`, its OSError as ``cannot write PATH: reason``."""
    try:
        with rio.atomic_path(path) as tmp:
            yield tmp
    except OSError as exc:
        raise CLIError(f"cannot write {path}: {exc.strerror or exc}") from None


def write_table(path: str, columns: dict, metadata: dict[str, str] | None = None) -> None:
    """Write columns to CSV or Parquet (by extension), atomically (:func:`roadest.artifact_files.write_columns`)."""
    p = Path(path)
    if p.suffix.lower() not in (".csv", ".parquet"):
        raise CLIError(f"output {path} must end in .csv or .parquet")
    if not p.absolute().parent.is_dir():
        raise CLIError(f"output directory {p.parent} does not exist")
    try:
        rio.write_columns(path, columns, metadata)
    except OSError as exc:
        raise CLIError(f"cannot write {path}: {exc.strerror or exc}") from None


def write_report(path: str, report) -> None:
    """Write a report's segments as CSV/Parquet, or GeoJSON for a ``.geojson`` name."""
    if is_geojson(path):
        try:
            collection = report.geojson()
        except ValueError as exc:
            raise CLIError(f"--report {path}: {exc}") from None
        with writing(path) as tmp:
            Path(tmp).write_text(json.dumps(collection) + "\n")
        return
    write_table(path, report.segment_columns(), {"units": drive.SEGMENT_TABLE_UNITS})


def write_sections(path: str, report) -> None:
    """Write a drive report's sections as CSV/Parquet, or GeoJSON (their geometry in the
    network) for a ``.geojson`` name."""
    if is_geojson(path):
        with writing(path) as tmp:
            Path(tmp).write_text(json.dumps(report.sections_geojson()) + "\n")
        return
    write_table(path, report.section_columns(), {"units": "m, m/km, m^3"})


def save_plot(fig, path: str) -> None:
    """Save a figure of :mod:`roadest.report.plots` (CLIError if it cannot be written)."""
    from ..report import plots

    try:
        plots.save_plot(fig, path)
    except OSError as exc:
        raise CLIError(f"cannot write {path}: {exc.strerror or exc}") from None


# ----------------------------------------------------------------------------- printed report


def _fmt(value, spec: str, none: str = "-") -> str:
    return none if value is None else format(value, spec)


def print_summary(summary: dict) -> None:
    """The whole road's Gd(n0), ISO class and IRI, on stdout."""
    gd, cls = summary["gd_n0"], summary["iso_class"]
    if gd is None:
        print("  fitted Gd(n0)   = - (no estimated piece of 20 m or more)")
    else:
        lo, hi = iso8608.LIMITS[cls]
        hi_txt = "inf" if math.isinf(hi) else f"{hi * 1e6:g}e-6"
        print(
            f"  fitted Gd(n0)   = {gd * 1e6:.4g}e-6 m^3 (ISO 8608 slope -2, band {BAND[0]}-{BAND[1]} cycles/m)"
        )
        print(f"  ISO 8608 class  = {cls} (Gd(n0) from {lo * 1e6:g}e-6 to {hi_txt} m^3)")
    print(f"  IRI             = {summary['iri_m_per_km']:.2f} m/km (ASTM E1926)")


def print_segments(records, args) -> None:
    """The segment table, on stdout (with the mean speed when the records have it)."""
    has_speed = any("mean_speed_m_s" in r for r in records)
    print(f"  per {args.segment:g} {args.segment_unit} segment:")
    print(
        "       start -      end m    IRI m/km  class  Gd(n0) 1e-6 m^3"
        + ("  speed m/s" if has_speed else "")
        + "  flag"
    )
    for r in records:
        gd = None if r["gd_n0"] is None else r["gd_n0"] * 1e6
        line = (
            f"    {r['start_m']:8.1f} - {r['end_m']:8.1f}   {_fmt(r['iri_m_per_km'], '8.2f', '       -')}"
            f"    {r['iso_class'] or '-':>3}  {_fmt(gd, '15.1f', '              -')}"
        )
        if has_speed:
            line += f"  {_fmt(r.get('mean_speed_m_s'), '9.2f', '        -')}"
        print(line + (f"  {r['flag_reason']}" if r["flag"] else ""))


def identified_text(ident: dict) -> str:
    """``m1 = 358 kg (+-6 %), k1 = ...`` for what an estimator identified (with the relative
    standard deviation where the estimator gives one)."""
    units = drive.IDENTIFIED
    parts = []
    for k, v in ident.items():
        if k.endswith("_sd_pct"):
            continue
        text = f"{k} = {v:.4g}{' ' + units[k] if units[k] else ''}"
        sd = ident.get(f"{k}_sd_pct")
        if sd is not None and math.isfinite(sd):
            text += f" (+-{sd:.2g} %)"
        parts.append(text)
    return ", ".join(parts)


def print_sections(records, source: str) -> None:
    """The section table (one row per section driven), on stdout."""
    print(f"  per section of {source} driven ({len(records)}):")
    if not records:
        print("    none: no stretch of the drive ran along a section (within 15 m and 45 degrees)")
        return
    width = max(8, *(len(str(r["id"])) for r in records))
    print(f"    {'id':<{width}}  length m  covered m   IRI m/km  class  flag")
    for r in records:
        print(
            f"    {str(r['id']):<{width}}  {r['length_m']:8.1f}  {r['covered_m']:9.1f}   "
            f"{_fmt(r['iri_m_per_km'], '8.2f', '       -')}  {r['iso_class'] or '-':>5}"
            + (f"  {r['flag_reason']}" if r["flag"] else "")
        )


def band_text(hz, speed: float) -> str:
    """``0.5 to 20 Hz (0.042 to 1.67 cycles/m at 12 m/s)`` for a trusted band."""
    lo, hi = hz
    if lo is None or hi is None or not (math.isfinite(lo) and math.isfinite(hi)):
        return "none (coherence below the threshold everywhere)"
    return f"{lo:.3g} to {hi:.3g} Hz ({lo / speed:.3g} to {hi / speed:.3g} cycles/m at {speed:.3g} m/s)"


def calibration_text(record: dict | None) -> str:
    """One line: which calibration the IRI rests on, or the :data:`roadest.drive.UNCALIBRATED_NOTE`."""
    if record is None:
        return "NOTE: " + drive.UNCALIBRATED_NOTE
    if record["kind"] == "iri_gain":
        lo, hi = record["speed_range_m_s"]
        return (
            f"calibrated by an IRI gain ({record['file']}: {record['iri_gain']:.4g}, fitted at "
            f"{lo:.3g} to {hi:.3g} m/s); {drive.IRI_GAIN_NOTE}"
        )
    if record.get("source") == "section_iri":
        speeds = record["speeds_m_s"]
        return (
            f"calibrated on section IRIs ({record['file']}: at {min(speeds):.3g} to "
            f"{max(speeds):.3g} m/s, IRI gain {record['iri_gain']:.4g} times (v / "
            f"{record['iri_speed_ref_m_s']:.3g} m/s) ^ {record['iri_speed_exponent']:.3g})"
        )
    r2 = ", ".join(f"{v:.3f}" for v in record["r2"])
    bands = "; ".join(band_text(b, v) for b, v in zip(record["trusted_hz"], record["speeds_m_s"]))
    return f"calibrated ({record['file']}: R^2 {r2}, trusted band {bands})"
