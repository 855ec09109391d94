"""``roadest calibrate``: calibrate a car with its phone once, on a road whose profile (or IRI)
is known, for ``roadest estimate --calibration``.

docs/modules.md (roadest.cli.calibrate) has the model, the reasoning and the measurements.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from .. import calibration, drive, halfcar, profile_files
from . import _common as c
from . import estimate
from ._common import CLIError


def add_parser(sub) -> argparse.ArgumentParser:
    """Add the ``calibrate`` command to the subparsers ``sub``."""
    r = sub.add_parser(
        "calibrate",
        help="calibrate a car with its phone on a road of known profile or IRI",
        description="Fit a half-car with its phone to drives over a road whose profile is known "
        "(--reference), or a gain on the IRI to a reference IRI per section (--reference-iri), and "
        "write it for 'roadest estimate --calibration'.",
    )
    r.add_argument(
        "recordings", metavar="RECORDING", nargs="+", help="drives over the reference road"
    )
    ref = r.add_mutually_exclusive_group(required=True)
    ref.add_argument(
        "--reference", metavar="PROFILE", help="reference profile (.csv, .parquet or .erd)"
    )
    ref.add_argument(
        "--reference-iri",
        metavar="SECTIONS.csv",
        help="reference IRI per section: start_m, end_m (m from each recording's first row), iri_m_per_km",
    )
    r.add_argument(
        "--channel", metavar="N|NAME", help="ERD channel of --reference (default: the first)"
    )
    r.add_argument("--out", required=True, metavar="CAL.yaml", help="the calibration file to write")
    r.add_argument(
        "--car",
        metavar="car.yaml",
        help="with --reference: the half-car to start from (keys: HalfCar fields, e.g. a and b for the "
        "measured wheelbase; default the sedan); with --reference-iri: the quarter-car of estimate --car",
    )
    r.add_argument(
        "--estimator",
        default=None,
        help="with --reference-iri: the estimator whose IRI the gain corrects (default: "
        f"{drive.DEFAULT_ESTIMATOR_TEXT})",
    )
    r.add_argument(
        "--allow-bound",
        action="store_true",
        help="write the calibration even when a parameter ended on a bound (a failed fit)",
    )
    c.add_speed_args(r, False, " (constant; only when the recordings have no speed column)")
    estimate.add_reader_args(r)
    r.add_argument("--json", action="store_true", help="print one JSON object and nothing else")
    r.set_defaults(func=run)
    return r


def read_halfcar(path: str | None) -> tuple[halfcar.HalfCar, str]:
    """The nominal half-car: :data:`roadest.halfcar.SEDAN` with a YAML's fields replaced."""
    if path is None:
        return halfcar.SEDAN, "the default sedan (roadest.halfcar.SEDAN)"
    data = c.read_yaml(path, "car file")
    fields = list(halfcar.UNITS)
    if not isinstance(data, dict):
        raise CLIError(f"car file {path} must be a mapping of half-car fields: {', '.join(fields)}")
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise CLIError(
            f"car file {path}: unknown half-car key(s) {', '.join(map(str, unknown))}; known: {', '.join(fields)}"
        )
    try:
        return halfcar.SEDAN.replace(**data), f"{path} (the sedan with {', '.join(data)})"
    except (ValueError, TypeError) as exc:
        raise CLIError(f"car file {path}: {exc}") from None


def _check_out(path: str) -> None:
    if Path(path).suffix.lower() not in (".yaml", ".yml"):
        raise CLIError(f"--out {path} must end in .yaml or .yml")
    if not Path(path).absolute().parent.is_dir():
        raise CLIError(f"output directory {Path(path).parent} does not exist")


def _recordings(args, quiet: bool):
    speed = c.speed_of(args)
    out = []
    for path in args.recordings:
        c.say(quiet, f"reading {path} ...")
        rec, read = estimate.read_recording(
            path, speed, c.speed_flag(args), **estimate.reader_options(args)
        )
        for line in read.lines():
            c.say(quiet, f"  {line}")
        out.append(rec)
    return out


def _profile_fit(args, quiet: bool) -> tuple[dict, list[str], list[str]]:
    nominal, label = read_halfcar(args.car)
    try:
        x, y, _ = profile_files.read_profile(args.reference, args.channel)
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    dx = profile_files.spacing(x)
    gx, gy = profile_files.resample(x, y, dx)
    recs = _recordings(args, quiet)
    drives, corrs = [], []
    for path, rec in zip(args.recordings, recs):
        try:
            d = calibration.drive(rec.sensors["a1"], rec.dt, distance=rec.distance)
            off, corr = calibration.align(nominal, gy, dx, d)
        except ValueError as exc:
            raise CLIError(f"{path}: {exc}") from None
        c.say(
            quiet,
            f"  {path} starts at {gx[0] + off:.2f} m on {args.reference} (correlation {corr:.3f})",
        )
        drives.append(d)
        corrs.append(corr)
    c.say(
        quiet,
        f"fitting the half-car from {label} to {len(drives)} drive(s), from these positions and "
        "one wheelbase either way ...",
    )
    try:
        cal = calibration.calibrate(drives, gy, dx, nominal)  # aligns again, as above
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    record = _profile_record(args, cal, gx[0], corrs)
    lines = _profile_lines(args, cal, nominal, record)
    return {"calibration": cal, "record": record}, lines, _bound_failures(cal, nominal)


def _bound_failures(cal, nominal) -> list[str]:
    """One line per fitted parameter that ended on its bound (with the bound)."""
    lims = calibration.bounds(nominal)
    return [
        f"{n} ended on its bound"
        + (f" ({lims[n][0]:.4g} to {lims[n][1]:.4g} {_unit(n)})" if n in lims else "")
        for n in cal.on_bound
    ]


def _profile_record(args, cal, x0: float, corrs) -> dict:
    """The JSON record of a profile calibration, with one entry per drive (``x0``: the
    reference's first distance, m)."""
    record = drive.calibration_record(cal, args.out)
    record["drives"] = [
        {
            "recording": p,
            "offset_m": float(x0 + o),
            "correlation": k,
            "mean_speed_m_s": v,
            "r2": r2,
            "trusted_hz": list(b),
            "trusted_cycles_m": list(bc),
        }
        for p, o, k, v, r2, b, bc in zip(
            args.recordings,
            cal.offsets_m,
            corrs,
            cal.speeds,
            cal.r2,
            cal.trusted_hz,
            cal.trusted_cycles_m,
        )
    ]
    return record


def _profile_lines(args, cal, nominal, record) -> list[str]:
    """What ``roadest calibrate --reference`` prints."""
    lines = [f"Half-car calibrated on {len(record['drives'])} drive(s) over {args.reference}:"]
    for dct in record["drives"]:
        lines.append(
            f"  {dct['recording']}: at {dct['offset_m']:.2f} m on the reference, mean {dct['mean_speed_m_s']:.3g} m/s, "
            f"R^2 = {dct['r2']:.4f}, trusted band {c.band_text(dct['trusted_hz'], dct['mean_speed_m_s'])}"
        )
    lines.append(
        "  fitted: "
        + ", ".join(
            f"{n} = {getattr(cal.car, n):.4g} {_unit(n)}".rstrip()
            for n in calibration.FIT_FIELDS
            if not (n.startswith("holder") and cal.car.holder_hz is None)
        )
        + f", gain = {cal.gain:.4g}"
    )
    if nominal.holder_hz is not None and cal.car.holder_hz is None:
        lines.append(
            "  the holder's resonance was not seen in the fit band (its frequency or damping "
            "ended on a bound): the phone is fitted as on a rigid mount"
        )
    lines.append(
        "  kept nominal: "
        + ", ".join(
            f"{n} = {getattr(cal.car, n):.4g} {_unit(n)}".rstrip()
            for n in ("m_body", "b", "k_tyre_front", "k_tyre_rear", "m_wheel_front", "m_wheel_rear")
        )
    )
    return lines


def _unit(name: str) -> str:
    unit = halfcar.UNITS.get(name, "m" if name == "phone_ahead_of_mid" else "")
    return "" if unit == "1" else unit


def _read_reference_iri(path: str) -> list[tuple[float, float, float]]:
    import pandas as pd

    if not Path(path).is_file():
        raise CLIError(f"--reference-iri {path} does not exist")
    try:
        df = pd.read_csv(path)
    except Exception as exc:  # pandas raises several types for unreadable files
        raise CLIError(f"cannot read --reference-iri {path}: {str(exc).splitlines()[0]}") from None
    need = ["start_m", "end_m", "iri_m_per_km"]
    missing = [k for k in need if k not in df.columns]
    if missing:
        raise CLIError(
            f"--reference-iri {path} needs columns {', '.join(need)}; missing {', '.join(missing)}"
        )
    v = df[need].apply(pd.to_numeric, errors="coerce").to_numpy(float)
    bad = np.flatnonzero(~np.all(np.isfinite(v), axis=1) | (v[:, 1] <= v[:, 0]) | (v[:, 2] < 0))
    if bad.size:
        raise CLIError(
            f"--reference-iri {path}: row {bad[0]} must have numbers with start_m < end_m and iri_m_per_km >= 0"
        )
    return [tuple(r) for r in v]


def _gain_fit(args, quiet: bool) -> tuple[dict, list[str], list[str]]:
    sections = _read_reference_iri(args.reference_iri)
    car, car_label, prior = c.read_car(args.car)
    est, ref, speeds, left_out = [], [], [], 0
    for path, rec in zip(args.recordings, _recordings(args, quiet)):
        name = args.estimator or drive.default_estimator(rec.sensors)
        options = drive.confined_options(name, rec.sensors)
        if prior and estimate.est_name_is(name, "adaptive"):
            options["car_prior"] = prior
        c.say(quiet, f"estimating {path} with {name!r} on {car_label} (uncalibrated) ...")
        try:
            rep = drive.drive_report(rec, name, car, label=path, **options)
        except ValueError as exc:
            raise CLIError(str(exc)) from None
        for start, end, value in sections:
            piece = next(
                (e for e in rep.estimates
                 if (e.k0 + e.report.start) * rep.dx <= start and end <= (e.k0 + e.report.stop - 1) * rep.dx),
                None,
            )  # fmt: skip
            if piece is None:
                left_out += 1
                continue
            xs = (piece.k0 + np.arange(piece.report.start, piece.report.stop)) * rep.dx
            est.append(
                float(calibration.section_iri(xs, piece.elevation[piece.report], [(start, end)])[0])
            )
            ref.append(value)
            speeds.append(piece.stretch.mean_speed)
    if not est:
        raise CLIError(
            f"no section of --reference-iri {args.reference_iri} lies inside an estimated stretch of the "
            f"recordings ({drive.recording.MARGIN_M:g} m are left out at each end of each)"
        )
    try:
        g = calibration.calibrate_iri_gain(est, ref)
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    gain = calibration.IriGain(g, (min(speeds), max(speeds)), name, args.car or "", len(est))
    err = 100 * np.abs(g * np.array(est) / np.maximum(np.array(ref), 1e-12) - 1)
    record = drive.calibration_record(gain, args.out)
    record.update(sections_left_out=left_out, residual_mean_pct=float(np.mean(err)))
    lines = [
        f"IRI gain fitted on {len(est)} section(s) of {args.reference_iri}: {g:.4g} "
        f"(at {min(speeds):.3g} to {max(speeds):.3g} m/s; after it the sections' IRI is off by "
        f"{np.mean(err):.1f} % in the mean)",
        f"  NOTE: {drive.IRI_GAIN_NOTE}",
    ]
    if left_out:
        lines.append(f"  {left_out} section(s) left out: not inside an estimated stretch")
    return {"calibration": gain, "record": record}, lines, []


def run(args) -> int:
    """Run ``roadest calibrate`` on parsed arguments; returns the exit status."""
    quiet = args.json
    _check_out(args.out)
    if args.reference_iri and args.channel:
        raise CLIError("--channel chooses an ERD channel of --reference; --reference-iri has none")
    fit = _gain_fit if args.reference_iri else _profile_fit
    result, lines, failures = fit(args, quiet)
    record = result["record"]
    record["failed"] = bool(failures)
    record["failures"] = failures
    write = not failures or args.allow_bound
    if write:
        cal = result["calibration"]
        with c.writing(args.out) as tmp:
            if isinstance(cal, calibration.IriGain):
                import yaml

                record_ = {**cal.to_dict(), "note": drive.IRI_GAIN_NOTE}
                Path(tmp).write_text(yaml.safe_dump(record_, sort_keys=False))
            else:
                cal.to_yaml(tmp)
    record["written"] = write
    if args.json:
        print(json.dumps(drive.json_ready(record)))
    else:
        print("\n".join(lines))
        for f in failures:
            print(f"  FAILURE: {f}: the fit is not a car")
        if write:
            print(
                f"wrote {args.out}"
                + (" (--allow-bound: with the FAILURE above)" if failures else "")
            )
    if failures and not args.allow_bound:
        raise CLIError(
            f"calibration failed: {'; '.join(failures)}; nothing written. Check that the reference is the "
            "road driven (the correlation above), drive at two speeds at least 1.3 times apart, give the "
            "measured wheelbase (--car with a and b), or write it anyway with --allow-bound"
        )
    return 0
