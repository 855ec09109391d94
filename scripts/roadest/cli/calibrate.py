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
        metavar="SECTIONS",
        help="reference IRI per section: a GeoJSON or GeoPackage of LineString sections with an id, an "
        "IRI property and optionally direction (+1/-1), matched to the drives by their positions; a "
        "CSV of positions (lat_start, lon_start, lat_end, lon_end, the IRI, optionally id, direction); "
        "or a CSV of distances (start_m, end_m from each recording's first row, the IRI)",
    )
    r.add_argument(
        "--channel", metavar="N|NAME", help="ERD channel of --reference (default: the first)"
    )
    r.add_argument("--out", required=True, metavar="CAL.yaml", help="the calibration file to write")
    r.add_argument(
        "--car",
        metavar="car.yaml",
        help="the half-car to start from (keys: HalfCar fields, e.g. a and b for the measured "
        "wheelbase, held as given; default the sedan)",
    )
    r.add_argument(
        "--iri-property",
        default="iri_m_per_km",
        metavar="NAME",
        help="with --reference-iri: the IRI column or property, m/km (default iri_m_per_km)",
    )
    r.add_argument(
        "--iri-model",
        choices=(*calibration.iri_fit.MODELS, "gain"),
        default="speed",
        help="with --reference-iri: fit a speed-dependent gain on the prior half-car (speed, the "
        "default), the half-car's parameters (halfcar), or both; or one gain on the IRI of the "
        "nominal quarter-car's estimate (gain: a sensor on a quarter-car-like wheel or body, "
        "not a phone in a cabin)",
    )
    r.add_argument(
        "--allow-refused",
        "--allow-bound",
        dest="allow_bound",
        action="store_true",
        help="write the calibration even when it failed (a drive, or the sections held out, "
        "predicted badly)",
    )
    c.add_speed_args(r, False, " (constant; only when the recordings have no speed column)")
    estimate.add_reader_args(r)
    r.add_argument("--json", action="store_true", help="print one JSON object and nothing else")
    r.set_defaults(func=run)
    return r


def read_halfcar(path: str | None) -> tuple[halfcar.HalfCar, str]:
    """The nominal half-car: :data:`roadest.halfcar.SEDAN` with a YAML's fields replaced."""
    car, label, _ = read_halfcar_given(path)
    return car, label


def read_halfcar_given(path: str | None) -> tuple[halfcar.HalfCar, str, list[str]]:
    """:func:`read_halfcar` and the fields the YAML gives (held as given by the fit)."""
    if path is None:
        return halfcar.SEDAN, "the default sedan (roadest.halfcar.SEDAN)", []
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
        car = halfcar.SEDAN.replace(**data)
    except (ValueError, TypeError) as exc:
        raise CLIError(f"car file {path}: {exc}") from None
    return (
        car,
        f"{path} (the sedan with {', '.join(data)})",
        [n for n in halfcar.UNITS if n in data],
    )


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
    nominal, label, given = read_halfcar_given(args.car)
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
        cal, judged = calibration.calibrate_judged(drives, gy, dx, nominal, held=tuple(given))
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    record = _profile_record(args, cal, gx[0], corrs)
    record.update(
        relative_sd=judged.relative_sd,
        held_at_prior=list(judged.held_at_prior),
        undetermined=list(judged.undetermined),
        predicted_r2=list(judged.predicted_r2),
        held_as_given=list(given),
    )
    lines = _profile_lines(args, cal, nominal, record, given)
    lines += _judged_lines(cal, nominal, judged, len(drives))
    return {"calibration": cal, "record": record}, lines, [judged.refused] if judged.refused else []


def _judged_lines(cal, nominal, judged, n_drives: int) -> list[str]:
    """What the fit determined, and how well it predicts."""
    lims = calibration.bounds(nominal)
    sd = judged.relative_sd
    lines = [
        "  uncertainty (1 sd): "
        + ", ".join(
            f"{n} {sd[n]:.2g} m" if n == "phone_ahead_of_mid" else f"{n} {100 * sd[n]:.2g} %"
            for n in sd
        )
    ]
    for n in cal.on_bound:
        if n in lims:
            lines.append(
                f"  {n} ended on its bound ({lims[n][0]:.4g} to {lims[n][1]:.4g} {_unit(n)}), "
                "determined by the drives: kept"
            )
    if judged.held_at_prior:
        lines.append(
            "  held at the prior (on a bound and not determined by the drives): "
            + ", ".join(judged.held_at_prior)
        )
    if judged.undetermined:
        lines.append(
            "  not determined by the drives (relative sd above "
            f"{calibration.fit.UNDETERMINED_SD:g}), kept as fitted: "
            + ", ".join(judged.undetermined)
        )
    r2 = ", ".join(f"{v:.4f}" for v in judged.predicted_r2)
    lines.append(
        f"  each drive predicted by the fit on the others: R^2 = {r2}"
        if n_drives > 1
        else f"  one drive: judged by its own R^2 = {r2} (give two drives to judge by prediction)"
    )
    return lines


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


def _profile_lines(args, cal, nominal, record, given=()) -> list[str]:
    """What ``roadest calibrate --reference`` prints."""
    lines = [f"Half-car calibrated on {len(record['drives'])} drive(s) over {args.reference}:"]
    for dct in record["drives"]:
        lines.append(
            f"  {dct['recording']}: at {dct['offset_m']:.2f} m on the reference, mean {dct['mean_speed_m_s']:.3g} m/s, "
            f"R^2 = {dct['r2']:.4f}, trusted band {c.band_text(dct['trusted_hz'], dct['mean_speed_m_s'])}"
        )
    fitted = [
        n
        for n in calibration.FIT_FIELDS
        if not (n.startswith("holder") and cal.car.holder_hz is None)
        and not calibration.fit.is_held("phone_ahead_of_mid" if n == "x_phone" else n, given)
    ]
    lines.append(
        "  fitted: "
        + ", ".join(f"{n} = {getattr(cal.car, n):.4g} {_unit(n)}".rstrip() for n in fitted)
        + f", gain = {cal.gain:.4g}"
        + (" (b = wheelbase - a)" if "a" in fitted else "")
    )
    if nominal.holder_hz is not None and cal.car.holder_hz is None:
        lines.append(
            "  the holder's resonance was not seen in the fit band (its frequency or damping "
            "ended on a bound): the phone is fitted as on a rigid mount"
        )
    if given:
        lines.append(
            f"  held as given ({args.car}): "
            + ", ".join(f"{n} = {_value_text(getattr(cal.car, n))} {_unit(n)}".rstrip() for n in given)
        )  # fmt: skip
    kept = [
        n
        for n in halfcar.UNITS
        if n not in set(fitted) | set(given) | ({"b"} if "a" in fitted else set())
    ]
    kept = [n for n in kept if not (n.startswith("holder") and cal.car.holder_hz is None)]
    if kept:
        lines.append(
            "  kept nominal: "
            + ", ".join(
                f"{n} = {_value_text(getattr(cal.car, n))} {_unit(n)}".rstrip() for n in kept
            )
        )
    return lines


def _unit(name: str) -> str:
    unit = halfcar.UNITS.get(name, "m" if name == "phone_ahead_of_mid" else "")
    return "" if unit == "1" else unit


def _iri_fit(args, quiet: bool) -> tuple[dict, list[str], list[str]]:
    from .. import reference_iri

    try:
        ref = reference_iri.read_reference(args.reference_iri, args.iri_property)
    except reference_iri.ReferenceError as exc:
        raise CLIError(str(exc)) from None
    nominal, label, given = read_halfcar_given(args.car)
    drives, tables, matched, drives_rec = [], [], [], []
    for path, rec in zip(args.recordings, _recordings(args, quiet)):
        if "a1" not in rec.sensors:
            raise CLIError(f"{path}: a calibration needs a1; the recording has {', '.join(rec.sensors)}")  # fmt: skip
        lat = lon = None
        if rec.fixes is not None:
            lat, lon = rec.fixes.at(rec.time)
        try:
            d = calibration.drive(rec.sensors["a1"], rec.dt, distance=rec.distance)
            table, ids = reference_iri.passes(ref, rec.distance, lat, lon)
        except ValueError as exc:
            raise CLIError(f"{path}: {exc}") from None
        c.say(quiet, f"  {path}: {len(table)} pass(es) over the sections of {args.reference_iri}")
        if len(table):
            drives.append(d)
            drives_rec.append((path, rec))
            tables.append(table)
            matched.append((path, ids))
    if args.iri_model == "gain":
        return _gain_fit(args, quiet, drives_rec, tables, matched)
    if not drives:
        how = (
            "their distances (m from each recording's first row) lie beyond every recording"
            if ref.table is not None
            else f"no recording passes within {reference_iri.TOLERANCE_M:g} m of a section over "
            f"{100 * reference_iri.MIN_COVER:g} % of its length, in its direction"
        )
        raise CLIError(f"no section of --reference-iri {args.reference_iri} matched: {how}")
    c.say(
        quiet,
        f"fitting the {args.iri_model!r} model from {label} to {sum(map(len, tables))} section "
        f"pass(es) of {len(drives)} drive(s) ...",
    )
    try:
        fit = calibration.calibrate_iri(
            drives, tables, nominal, model=args.iri_model, held=tuple(given)
        )
    except ValueError as exc:
        raise CLIError(f"--reference-iri {args.reference_iri}: {exc}") from None
    cal = fit.calibration
    record = drive.calibration_record(cal, args.out)
    record.update(
        fit=fit.as_dict(),
        model=args.iri_model,
        reference_iri=args.reference_iri,
        drives=[
            {"recording": p, "mean_speed_m_s": v, "sections": ids}
            for (p, ids), v in zip(matched, cal.speeds)
        ],
    )
    lo, hi = min(cal.speeds), max(cal.speeds)
    lines = [
        f"Calibrated on {fit.sections} section pass(es) of {args.reference_iri} "
        f"({len(drives)} drive(s) at {lo:.3g} to {hi:.3g} m/s), model {args.iri_model!r}:"
    ]
    by = {}
    for p in fit.parameters:
        by.setdefault(p.status, []).append(p)
    for status in ("fitted", "on bound"):
        if status in by:
            lines.append(f"  {status}: " + ", ".join(_param_text(p) for p in by[status]))
    if "held at prior (undetermined)" in by:
        lines.append(
            "  held at the prior (the section IRIs do not determine them): "
            + ", ".join(f"{p.name} = {p.value:.4g} {_unit(p.name)}".rstrip() for p in by["held at prior (undetermined)"])
        )  # fmt: skip
    if given:
        lines.append(
            f"  held as given ({args.car}): "
            + ", ".join(f"{n} = {_value_text(getattr(cal.car, n))} {_unit(n)}".rstrip() for n in given)
        )  # fmt: skip
    rest = [n for n in halfcar.UNITS if n not in set(given) | _fields_of(fit.parameters)]
    lines.append(
        f"  held at the prior car ({label}): "
        + ", ".join(f"{n} = {_value_text(getattr(cal.car, n))} {_unit(n)}".rstrip() for n in rest)
    )
    lines.append(
        f"  sections' IRI after the fit: {fit.residual_pct:.1f} % off in the mean; each half of "
        f"them predicted from the other: {fit.held_out_pct:.1f} %"
        + "".join(f"; {v:.3g} m/s predicted from the others: {e:.1f} %" for v, e in fit.speed_out_pct.items())
    )  # fmt: skip
    if hi < 1.3 * lo:
        lines.append(
            "  NOTE: the drives' speeds are less than 1.3 times apart: the speed dependence is "
            "not determined; the IRI is trusted at "
            + (f"{lo:.3g} m/s only" if hi < 1.02 * lo else f"{lo:.3g} to {hi:.3g} m/s only")
        )
    else:
        below, above = calibration.iri_fit.TRUSTED_SPEEDS
        lines.append(
            f"  trusted at {below * lo:.3g} to {above * hi:.3g} m/s ({below:g} times the slowest "
            f"drive's speed to {above:g} times the fastest; docs/real-car.md)"
        )
        record["trusted_speeds_m_s"] = [below * lo, above * hi]
    failures = [fit.refused] if fit.refused else []
    return {"calibration": cal, "record": record}, lines, failures


def _gain_fit(args, quiet: bool, recs, tables, matched) -> tuple[dict, list[str], list[str]]:
    """``--iri-model gain``: one gain on the IRI per section of the nominal quarter-car's
    uncalibrated estimate (:func:`roadest.calibration.calibrate_iri_gain`)."""
    if not recs:
        raise CLIError(f"no section of --reference-iri {args.reference_iri} matched the recordings")
    car, car_label, _ = c.read_car(None)
    est, ref, speeds, left_out = [], [], [], 0
    for (path, rec), table in zip(recs, tables):
        name = drive.default_estimator(rec.sensors)
        c.say(quiet, f"estimating {path} with {name!r} on {car_label} (uncalibrated) ...")
        try:
            rep = drive.drive_report(
                rec, name, car, label=path, **drive.confined_options(name, rec.sensors)
            )
        except ValueError as exc:
            raise CLIError(str(exc)) from None
        for start, end, value in table:
            piece = next(
                (e for e in rep.estimates
                 if (e.k0 + e.report.start) * rep.dx <= start and end <= (e.k0 + e.report.stop - 1) * rep.dx),
                None,
            )  # fmt: skip
            if piece is None:
                left_out += 1
                continue
            xs = (piece.k0 + np.arange(piece.report.start, piece.report.stop)) * rep.dx
            road = piece.elevation[piece.report]
            est.append(float(calibration.section_iri(xs, road, [(start, end)])[0]))
            ref.append(float(value))
            speeds.append(piece.stretch.mean_speed)
    if not est:
        raise CLIError(
            f"no section of --reference-iri {args.reference_iri} lies inside an estimated stretch "
            f"of the recordings ({drive.recording.MARGIN_M:g} m are left out at each end of each)"
        )
    try:
        g = calibration.calibrate_iri_gain(est, ref)
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    gain = calibration.IriGain(g, (min(speeds), max(speeds)), name, "", len(est))
    err = 100 * np.abs(g * np.array(est) / np.maximum(np.array(ref), 1e-12) - 1)
    record = drive.calibration_record(gain, args.out)
    record.update(
        model="gain",
        reference_iri=args.reference_iri,
        sections_left_out=left_out,
        residual_mean_pct=float(np.mean(err)),
        drives=[{"recording": p, "sections": ids} for p, ids in matched],
    )
    lines = [
        f"IRI gain fitted on {len(est)} section pass(es) of {args.reference_iri}: {g:.4g} (at "
        f"{min(speeds):.3g} to {max(speeds):.3g} m/s; after it the sections' IRI is off by "
        f"{np.mean(err):.1f} % in the mean)",
        f"  NOTE: {drive.IRI_GAIN_NOTE}",
    ]
    if left_out:
        lines.append(f"  {left_out} section pass(es) left out: not inside an estimated stretch")
    return {"calibration": gain, "record": record}, lines, []


def _fields_of(parameters) -> set[str]:
    """The HalfCar fields the fit's parameters set (``a`` sets ``b``; the phone ``x_phone``)."""
    out = set()
    for p in parameters:
        out |= {"a": {"a", "b"}, "phone_ahead_of_mid": {"x_phone"}}.get(p.name, {p.name})
    return out


def _value_text(v) -> str:
    return "none (rigid mount)" if v is None else f"{v:.4g}"


def _param_text(p) -> str:
    unit = _unit(p.name)
    sd = ""
    if p.sd == p.sd:  # not NaN
        sd = (
            f" +- {100 * p.sd:.2g} %"
            if p.name not in calibration.iri_fit.LINEAR
            else f" +- {p.sd:.2g}"
        )
        sd += " (1 sd)"
    return f"{p.name} = {p.value:.4g}{(' ' + unit) if unit else ''}{sd}"


def run(args) -> int:
    """Run ``roadest calibrate`` on parsed arguments; returns the exit status."""
    quiet = args.json
    _check_out(args.out)
    if args.reference_iri and args.channel:
        raise CLIError("--channel chooses an ERD channel of --reference; --reference-iri has none")
    if args.reference and (args.iri_property != "iri_m_per_km" or args.iri_model != "speed"):
        raise CLIError("--iri-property and --iri-model go with --reference-iri, not --reference")
    if args.reference_iri and args.iri_model == "gain" and args.car:
        raise CLIError("--iri-model gain corrects the nominal quarter-car's estimate; --car is for the half-car models")  # fmt: skip
    fit = _iri_fit if args.reference_iri else _profile_fit
    result, lines, failures = fit(args, quiet)
    record = result["record"]
    record["failed"] = bool(failures)
    record["failures"] = failures
    write = not failures or args.allow_bound
    if write:
        cal = result["calibration"]
        with c.writing(args.out) as tmp:
            cal.to_yaml(tmp)
    record["written"] = write
    if args.json:
        print(json.dumps(drive.json_ready(record)))
    else:
        print("\n".join(lines))
        for f in failures:
            print(f"  FAILURE: {f}")
        if write:
            print(
                f"wrote {args.out}"
                + (" (--allow-refused: with the FAILURE above)" if failures else "")
            )
    if failures and not args.allow_bound:
        raise CLIError(
            f"calibration failed: {'; '.join(failures)}; nothing written. Check that the reference is the "
            "road driven (the correlation above), drive at two speeds at least 1.3 times apart, give what "
            "you measured of the car (--car, e.g. m_body, a and b), or write it anyway with --allow-refused"
        )
    return 0
