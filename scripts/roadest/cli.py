"""The ``roadest`` console command: estimate a road from a recording, report a measured
profile's IRI, or simulate a recording.

::

    roadest estimate RECORDING [--speed V | --speed-kmh V] [--estimator adaptive] [--car car.yaml]
                     [--segment 100] [--segment-unit m|mi] [--out profile.csv]
                     [--report segments.csv|segments.geojson] [--plot drive.png] [--json]
    roadest iri PROFILE [--channel N|NAME] [--segment 100] [--segment-unit m|mi]
                [--report segments.csv] [--plot profile.png] [--json]
    roadest simulate --class C (--speed V | --speed-kmh V) --length L [--sensors a1,a2,deflection]
                     [--snr-db 9.5] [--seed N] [--car car.yaml] [--dt 0.001] --out recording.csv

``estimate`` reads a recording (CSV or Parquet; columns, conditioning, speed and positions
as :mod:`roadest.recording` describes: ``time``, ``a1`` and optionally ``a2``,
``deflection``; the speed as a ``speed`` or ``speed_kmh`` column, as ``lat``/``lon``
positions, or as a constant ``--speed``/``--speed-kmh``). It estimates the road in time over
every stretch between stops with the chosen estimator (default ``adaptive``, which
identifies the vehicle; ``--estimator wiener`` etc. for the others), maps it to distance,
and reports, leaving out :data:`roadest.recording.MARGIN_M` metres at each end of every
stretch: Gd(n0) fitted with the ISO slope -2 over 0.05 to 1 cycles/m, the ISO 8608 class,
and the IRI (ASTM E1926), for the whole drive and per segment (``--segment``, 100 m by
default, in ``--segment-unit`` m or mi), each segment with its distances, mean speed,
positions (when recorded) and a flag for segments that are short or include a stop.

Outputs: ``--out`` (``.csv``/``.parquet``) writes the estimated *profile* on the distance
grid (``distance_m``, ``elevation_m``, ``reported``); ``--report`` writes the *segments*, as
CSV/Parquet or, for a name ending in ``.geojson``, as GeoJSON (one LineString per segment,
only when positions were recorded); ``--json`` prints the whole report as one JSON object;
``--plot`` draws the profile and the IRI per segment coloured by ISO class.

``iri`` reads a measured profile (CSV ``distance_m, elevation_m`` or ERD, see
:mod:`roadest.profiles`) and gives the same segment report, with the profile's PSD against
the ISO 8608 classes in ``--plot``.

``simulate`` writes a recording of the paper's quarter-car (or ``--car``) over a random ISO
8608 road at a constant speed, with ``true_elevation_m``, the road under the tyre at each
time (m), which ``estimate`` ignores.

Every bad input gives a one-line ``roadest: error: ...`` on stderr and exit status 1 (2 for
command-line usage errors, from argparse), writes nothing, and never shows a traceback.
"""

from __future__ import annotations

import argparse
import json
import math
import secrets
import sys
from pathlib import Path

import numpy as np

from . import conditions, config, estimators, iso8608, noise, profiles, recording, units, vehicle
from . import io as rio

MARGIN_M = recording.MARGIN_M
"""Distance dropped at each end of every stretch before Gd(n0) and IRI are computed, m (as the study's margin_m)."""
FIT_BAND = units.BAND
"""Spatial band of the Gd(n0) fit, cycles/m."""
SEGMENT_M = recording.SEGMENT_M
"""Default IRI reporting segment, m."""
MIN_STRETCH_M = recording.MIN_CENTRAL_M
"""Shortest reported part of a stretch, m (a stretch needs 2 MARGIN_M + MIN_STRETCH_M)."""
DEFAULT_ESTIMATOR = "adaptive"
"""The estimator ``estimate`` runs unless told otherwise: it identifies the vehicle (m1, k1, c1)."""
SIM_DX = 0.05
"""Spatial spacing of simulated roads, m (as the study's dx_m)."""
SIM_TAPER_M = 5.0
"""Half-cosine taper at the start of simulated roads, m (as the study's taper_m)."""
SIM_DT = 1e-3
"""Default time step of simulated recordings, s."""
PROFILE_SUFFIXES = (".csv", ".parquet")
REPORT_SUFFIXES = (".csv", ".parquet", ".geojson")
PLOT_SUFFIXES = (".png", ".pdf", ".svg")
IDENTIFIED = {"m1": "kg", "k1": "N/m", "c1": "N s/m", "waviness": ""}
"""Identified quantities an estimator's info may hold, printed and reported when present."""


class CLIError(Exception):
    """A user-facing error: printed as one line, exit status 1."""


# ----------------------------------------------------------------------------- helpers


def _say(quiet: bool, *parts) -> None:
    if not quiet:
        print(*parts, file=sys.stderr, flush=True)


def _speed(args) -> float | None:
    """The constant speed of ``--speed``/``--speed-kmh`` in m/s, or None when neither is given."""
    if args.speed is not None:
        return _checked(config.check_speed, args.speed, "--speed", "m/s")
    if args.speed_kmh is not None:
        return _checked(config.check_speed, args.speed_kmh, "--speed-kmh", "km/h") / 3.6
    return None


def _speed_flag(args) -> str:
    return "--speed" if args.speed is not None else "--speed-kmh"


def load_car(path: str | None) -> tuple[vehicle.QuarterCar, str]:
    """Read a quarter-car YAML (keys m1, m2, k1, k2, c1, SI units, and optionally the real
    car's c2, damper_ratio, k3, bump_stop_m, k_bump, lift_off; checked by
    :func:`roadest.config.check_car`); None gives the paper's car.

    Returns
    -------
    car : QuarterCar
    label : str
        For the human output.
    """
    if path is None:
        return vehicle.PAPER_CAR, "the paper's car (Table 1)"
    data = _read_yaml(path, "car file")
    car = _checked(config.check_car, data, f"car file {path}", optional=True)
    shown = [f for f in vehicle.ALL_FIELDS if f in data]
    return (
        car,
        f"{path} ({', '.join(f'{f} = {data[f]:g}' if f != 'lift_off' else f'lift_off = {data[f]}' for f in shown)})",
    )


def _read_yaml(path: str, what: str):
    """The YAML document of ``path`` (CLIError naming ``what`` if missing or not YAML)."""
    import yaml

    p = Path(path)
    if not p.is_file():
        raise CLIError(f"{what} {path} does not exist")
    try:
        return yaml.safe_load(p.read_text())
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise CLIError(f"{what} {path} is not valid YAML: {first}") from None


def _checked(check, *args, **kwargs):
    """A check of :mod:`roadest.config` (shared with the workflow), its error as a CLIError."""
    try:
        return check(*args, **kwargs)
    except config.ConfigError as exc:
        raise CLIError(str(exc)) from None


def read_table(path: str):
    """Read a CSV or Parquet file into a pandas DataFrame (CLIError if it cannot be read)."""
    import pandas as pd

    p = Path(path)
    if not p.exists():
        raise CLIError(f"recording {path} does not exist")
    if not p.is_file():
        raise CLIError(f"recording {path} is not a file")
    suffix = p.suffix.lower()
    try:
        if suffix in (".parquet", ".pq"):
            return pd.read_parquet(p)
        if suffix in (".csv", ".txt"):
            return pd.read_csv(p)
    except Exception as exc:  # pandas / pyarrow raise many types for unreadable files
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise CLIError(f"cannot read recording {path}: {first}") from None
    raise CLIError(f"recording {path} must be .csv or .parquet, got {suffix or 'no extension'}")


def write_table(
    path: str, columns: dict[str, np.ndarray], metadata: dict[str, str] | None = None
) -> None:
    """Write columns to CSV or Parquet (by extension), atomically (:func:`roadest.io.write_columns`)."""
    p = Path(path)
    if p.suffix.lower() not in (".csv", ".parquet"):
        raise CLIError(f"output {path} must end in .csv or .parquet")
    if not p.absolute().parent.is_dir():
        raise CLIError(f"output directory {p.parent} does not exist")
    try:
        rio.write_columns(path, columns, metadata)
    except OSError as exc:
        raise CLIError(f"cannot write {path}: {exc.strerror or exc}") from None


def _check_output_suffix(path: str | None, allowed: tuple[str, ...], what: str) -> None:
    if path is not None and Path(path).suffix.lower() not in allowed:
        raise CLIError(f"{what} {path} must end in {', '.join(allowed[:-1])} or {allowed[-1]}")


def _check_outputs(args) -> None:
    """Check every output name before any work (nothing is written on an error)."""
    out = getattr(args, "out", None)
    if out is not None and Path(out).suffix.lower() == ".geojson":
        raise CLIError(
            f"--out writes the estimated profile (.csv or .parquet); write the segment report as "
            f"GeoJSON with --report {out}"
        )
    _check_output_suffix(out, PROFILE_SUFFIXES, "--out")
    _check_output_suffix(args.report, REPORT_SUFFIXES, "--report")
    _check_output_suffix(args.plot, PLOT_SUFFIXES, "--plot")
    for name in (out, args.report, args.plot):
        if name is not None and not Path(name).absolute().parent.is_dir():
            raise CLIError(f"output directory {Path(name).parent} does not exist")


def _segment_m(args) -> float:
    try:
        return recording.segment_length(args.segment, args.segment_unit)
    except ValueError as exc:
        raise CLIError(f"--segment-unit/--segment: {exc}") from None


def _segment_text(args) -> str:
    return f"{args.segment:g} {args.segment_unit}"


def _json_ready(value):
    """NaN and inf to None, numpy scalars to Python (strict JSON)."""
    if isinstance(value, dict):
        return {k: _json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_ready(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _write_text(path: str, text: str) -> None:
    try:
        with rio.atomic_path(path) as tmp:
            Path(tmp).write_text(text)
    except OSError as exc:
        raise CLIError(f"cannot write {path}: {exc.strerror or exc}") from None


def write_report(path: str, records: list[dict], lines: list | None) -> None:
    """Write the segment records as CSV/Parquet, or GeoJSON for a ``.geojson`` name."""
    if Path(path).suffix.lower() == ".geojson":
        if not lines:
            raise CLIError(
                f"--report {path}: GeoJSON needs positions, and the input has none (record lat, lon)"
            )
        _write_text(path, json.dumps(_json_ready(recording.geojson(records, lines))) + "\n")
        return
    keys = list(records[0]) if records else ["start_m", "end_m"]
    write_table(
        path, {k: [r.get(k) for r in records] for k in keys}, {"units": "m, m/km, m^3, m/s"}
    )


def _fmt(value, spec: str, none: str = "-") -> str:
    return none if value is None else format(value, spec)


def _print_segments(records: list[dict], title: str) -> None:
    has_speed = any("mean_speed_m_s" in r for r in records)
    print(f"  {title}:")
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


def _print_summary(summary: dict) -> None:
    gd, cls = summary["gd_n0"], summary["iso_class"]
    if gd is None:
        print("  fitted Gd(n0)   = - (no estimated piece of 20 m or more)")
    else:
        lo, hi = iso8608.LIMITS[cls]
        hi_txt = "inf" if math.isinf(hi) else f"{hi * 1e6:g}e-6"
        print(
            f"  fitted Gd(n0)   = {gd * 1e6:.4g}e-6 m^3 (ISO 8608 slope -2, band {FIT_BAND[0]}-{FIT_BAND[1]} cycles/m)"
        )
        print(f"  ISO 8608 class  = {cls} (Gd(n0) from {lo * 1e6:g}e-6 to {hi_txt} m^3)")
    print(f"  IRI             = {summary['iri_m_per_km']:.2f} m/km (ASTM E1926)")


def _identified(info: dict) -> dict:
    return {k: float(info[k]) for k in IDENTIFIED if k in info and info[k] is not None}


def _identified_text(ident: dict) -> str:
    return ", ".join(
        f"{k} = {v:.4g}{' ' + IDENTIFIED[k] if IDENTIFIED[k] else ''}" for k, v in ident.items()
    )


# ----------------------------------------------------------------------------- estimate


def _stretch_record(st) -> dict:
    """Where and when a stretch between stops lies (m, s) and its mean speed (m/s)."""
    return {
        "start_m": st.start_m,
        "end_m": st.end_m,
        "start_s": st.start_s,
        "end_s": st.end_s,
        "mean_speed_m_s": st.mean_speed,
    }


def cmd_estimate(args) -> int:
    quiet = args.json
    _check_outputs(args)
    segment_m = _segment_m(args)
    speed = _speed(args)
    car, car_label = load_car(args.car)
    try:
        est = estimators.get(args.estimator)
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    if est.oracle:
        raise CLIError(
            f"estimator {est.name!r} is an oracle (it needs the true road); choose a blind one: {', '.join(n for n in estimators.NAMES if not estimators.is_oracle(n))}"
        )
    _say(quiet, f"reading {args.recording} ...")
    df = read_table(args.recording)
    columns = [str(c) for c in df.columns]
    speed_cols = [c for c in recording.SPEED_COLUMNS if c in columns]
    if speed is not None and speed_cols:
        raise CLIError(
            f"{_speed_flag(args)} was given, but {args.recording} has a '{speed_cols[0]}' column: give "
            f"the speed one way only (drop {_speed_flag(args)} to use the column)"
        )
    try:
        rec = recording.condition(df, speed=speed, label=args.recording)
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    missing = [s for s in est.sensors if s not in rec.sensors]
    if missing:
        raise CLIError(
            f"estimator {est.name!r} needs sensor column(s) {', '.join(est.sensors)}; {args.recording} lacks {', '.join(missing)} "
            f"(it has {', '.join(rec.sensors)})"
        )
    if args.report and Path(args.report).suffix.lower() == ".geojson" and rec.fixes is None:
        raise CLIError(
            f"--report {args.report}: GeoJSON needs positions, and {args.recording} has no 'lat' and 'lon' columns "
            "(write --report segments.csv instead)"
        )
    g = rec.grid
    notes = []
    if g.resampled:
        notes.append(
            f"resampled to a uniform {g.dt * 1e3:.4g} ms grid ({g.irregular} step(s) more than "
            f"{recording.JITTER:.0%} off the median)"
        )
    v_top = float(np.max(rec.speed))
    if v_top > 0 and g.rate_hz / 2 / v_top < 1.0:
        notes.append(
            f"at {g.rate_hz:.4g} Hz and up to {v_top:.3g} m/s the recording resolves wavelengths "
            f"down to {2 * v_top / g.rate_hz:.2g} m only (the IRI needs about 1 m)"
        )
    if rec.speed_source == "constant":
        speed_txt = f"speed {v_top:.4g} m/s (constant)"
    else:
        where = (
            "lat/lon positions"
            if rec.speed_source == "positions"
            else f"'{rec.speed_source.split()[-1]}'"
        )
        speed_txt = f"speed {np.min(rec.speed):.3g} to {v_top:.3g} m/s (from {where})"
    _say(
        quiet,
        f"  {rec.rows} rows, {g.rate_hz:.4g} Hz, {(g.n - 1) * g.dt:.1f} s, {rec.distance[-1]:.1f} m; {speed_txt}; "
        f"sensors {', '.join(rec.sensors)} (offsets removed: "
        f"{', '.join(f'{s} {o:.4g} {estimators.SENSOR_UNITS[s]}' for s, o in rec.offsets.items())})",
    )
    for note in notes:
        _say(quiet, f"  note: {note}")
    _say(quiet, f"estimating the road with {est.name!r} on {car_label}, stretch by stretch ...")
    try:
        done, skipped, stops = recording.estimate_drive(rec, est.name, car)
    except ValueError as exc:
        raise CLIError(f"estimator {est.name!r} cannot use this recording: {exc}") from None
    stretches = []
    for e in done:
        st, ident = e.stretch, _identified(e.info)
        flagged = bool(e.info.get("flag", False))
        stretches.append(
            {
                **_stretch_record(st),
                "band_speed_m_s": e.band_speed,
                "estimated": True,
                "reported_from_m": (e.k0 + e.report.start) * recording.DX_M,
                "reported_to_m": (e.k0 + e.report.stop - 1) * recording.DX_M,
                "identified": ident,
                "flag": flagged,
                "reason": None,
            }
        )
        _say(
            quiet,
            f"  {st.start_m:.1f} to {st.end_m:.1f} m (t = {st.start_s:.2f} to {st.end_s:.2f} s, mean "
            f"{st.mean_speed:.3g} m/s, band speed {e.band_speed:.3g} m/s)"
            + (f": identified {_identified_text(ident)}" if ident else "")
            + (" -- flagged by the estimator (not converged or implausible)" if flagged else ""),
        )
    for st in skipped:
        stretches.append({**_stretch_record(st), "estimated": False, "reason": st.reason})
        _say(quiet, f"  left out {st.start_m:.1f} to {st.end_m:.1f} m: {st.reason}")
    for stop in stops:
        _say(
            quiet,
            f"  left out a stop (below {recording.MIN_SPEED:g} m/s) at {stop['at_m']:.1f} m, t = "
            f"{stop['start_s']:.2f} to {stop['end_s']:.2f} s",
        )
    stretches.sort(key=lambda d: d["start_s"])
    if not done:
        reasons = "; ".join(st.reason for st in skipped) or "the vehicle never moved"
        raise CLIError(f"no stretch of {args.recording} could be estimated: {reasons}")
    dx = recording.DX_M
    pieces = [
        recording.Piece(
            (e.k0 + e.report.start) * dx,
            e.elevation[e.report],
            "the estimator flagged this stretch" if bool(e.info.get("flag", False)) else None,
        )
        for e in done
    ]
    records = recording.segment_records(pieces, dx, segment_m)
    lines = recording.add_drive(records, rec)
    summary = recording.summarise(pieces, dx)
    result = {
        "estimator": est.name,
        "gd_n0": summary["gd_n0"],
        "iso_class": summary["iso_class"],
        "iri_m_per_km": summary["iri_m_per_km"],
        "reported_m": summary["length_m"],
        "segment_m": segment_m,
        "segment": {"length": args.segment, "unit": args.segment_unit},
        "recording": {
            "rows": rec.rows,
            "rate_hz": g.rate_hz,
            "duration_s": (g.n - 1) * g.dt,
            "length_m": float(rec.distance[-1]),
            "speed_source": rec.speed_source,
            "offsets": rec.offsets,
            "resampled": g.resampled,
            "irregular_steps": g.irregular,
            "positions": rec.fixes is not None,
            "notes": notes,
        },
        "stretches": stretches,
        "stops": stops,
        "segments": records,
    }
    if args.out:
        x = np.concatenate([(e.k0 + np.arange(e.elevation.size)) * dx for e in done])
        y = np.concatenate([e.elevation for e in done])
        reported = np.concatenate(
            [
                (np.arange(e.elevation.size) >= e.report.start)
                & (np.arange(e.elevation.size) < e.report.stop)
                for e in done
            ]
        )
        write_table(
            args.out,
            {"distance_m": x, "elevation_m": y, "reported": reported},
            {"dx_m": repr(dx), "estimator": est.name, "units": "m"},
        )
        _say(quiet, f"wrote the estimated profile ({x.size} points every {dx:g} m) to {args.out}")
    if args.report:
        write_report(args.report, records, lines)
        _say(quiet, f"wrote {len(records)} segment(s) to {args.report}")
    if args.plot:
        from .report import plots

        title = f"{est.name} from {Path(args.recording).name}"
        _save_plot(plots.drive_figure(done, records, summary, title, dx), args.plot)
        _say(quiet, f"wrote the plot to {args.plot}")
    if args.json:
        print(json.dumps(_json_ready(result)))
        return 0
    print(
        f"Road estimated by {est.name!r} from {args.recording}: {summary['length_m']:.1f} m reported "
        f"({MARGIN_M:.0f} m left out at each end of "
        + (
            "the run"
            if len(done) == 1 and not stops and not skipped
            else f"each of {len(done)} stretch{'es' if len(done) > 1 else ''} between stops"
        )
        + ")"
    )
    _print_summary(summary)
    _print_segments(records, f"per {_segment_text(args)} segment")
    return 0


def _save_plot(fig, path: str) -> None:
    """Save a figure of :mod:`roadest.report.plots` (CLIError if it cannot be written)."""
    from .report import plots

    try:
        plots.save_plot(fig, path)
    except OSError as exc:
        raise CLIError(f"cannot write {path}: {exc.strerror or exc}") from None


# ----------------------------------------------------------------------------- iri


def cmd_iri(args) -> int:
    quiet = args.json
    _check_outputs(args)
    segment_m = _segment_m(args)
    if args.report and Path(args.report).suffix.lower() == ".geojson":
        raise CLIError(
            f"--report {args.report}: GeoJSON needs positions, and a profile file has none (write --report segments.csv)"
        )
    _say(quiet, f"reading {args.profile} ...")
    try:
        distance, elevation, meta = profiles.read_profile(args.profile, args.channel)
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    dx = profiles.spacing(distance)
    x, y = profiles.resample(distance, elevation, dx)
    _say(
        quiet,
        f"  {distance.size} points, {distance[-1] - distance[0]:.1f} m ({meta['format']}, distance in "
        f"{meta['distance_unit']}, elevation in {meta['elevation_unit']}"
        + (
            f", channel {meta['channel']} of {', '.join(meta['channels'])}"
            if meta["channel"]
            else ""
        )
        + f"), on a {dx:.4g} m grid",
    )
    piece = recording.Piece(float(x[0]), y)
    records = recording.segment_records([piece], dx, segment_m)
    summary = recording.summarise([piece], dx)
    result = {
        "profile": str(args.profile),
        "format": meta["format"],
        "channel": meta["channel"],
        "dx_m": dx,
        "gd_n0": summary["gd_n0"],
        "iso_class": summary["iso_class"],
        "iri_m_per_km": summary["iri_m_per_km"],
        "length_m": summary["length_m"],
        "segment_m": segment_m,
        "segment": {"length": args.segment, "unit": args.segment_unit},
        "segments": records,
    }
    if args.report:
        write_report(args.report, records, None)
        _say(quiet, f"wrote {len(records)} segment(s) to {args.report}")
    if args.plot:
        from .report import plots

        fig = plots.profile_figure(x, y, dx, records, summary, Path(args.profile).name)
        _save_plot(fig, args.plot)
        _say(quiet, f"wrote the plot to {args.plot}")
    if args.json:
        print(json.dumps(_json_ready(result)))
        return 0
    print(f"Measured profile {args.profile}: {summary['length_m']:.1f} m every {dx:.4g} m")
    _print_summary(summary)
    _print_segments(records, f"per {_segment_text(args)} segment")
    return 0


# ----------------------------------------------------------------------------- simulate


def load_events(path: str) -> dict:
    """A road-features file for ``simulate --events``: YAML (or JSON) holding a list of
    events, or a mapping with ``events``, ``event_rates`` and ``envelope_m`` (the ``road``
    part of a realism condition; see config/README.md and :mod:`roadest.features`)."""
    data = _read_yaml(path, "events file")
    spec = {"events": data} if isinstance(data, list) else data
    allowed = ("events", "event_rates", "envelope_m")
    if not isinstance(spec, dict) or not spec or set(spec) - set(allowed):
        raise CLIError(
            f"events file {path} must hold a list of events, or a mapping with {', '.join(allowed)}"
        )
    return spec


def cmd_simulate(args) -> int:
    _check_output_suffix(args.out, (".csv", ".parquet"), "--out")
    speed = _speed(args)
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
    sensors = list(_checked(config.check_sensors, sensors, "--sensors"))
    snr = _checked(config.check_snr_db, args.snr_db, "--snr-db")
    car, car_label = load_car(args.car)
    dt = _checked(config.check_dt, args.dt, [car], "--dt", "this car")
    # The world the recording comes from: a realism condition's road, car and recorder parts.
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
    recorder_spec = {} if args.rate is None else {"rate_hz": args.rate}
    if args.rate is not None:
        need = 2 * FIT_BAND[1] * speed
        if not (math.isfinite(args.rate) and need <= args.rate <= 1 / dt):
            raise CLIError(
                f"--rate must be in [{need:.3g}, {1 / dt:g}] Hz: at least twice the band's upper"
                f" frequency ({FIT_BAND[1]} cycles/m at {speed:.4g} m/s) and at most 1/--dt, got {args.rate:g}"
            )
    seed = args.seed if args.seed is not None else secrets.randbits(32)
    rng = np.random.default_rng(seed)
    measured = None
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
    _say(False, f"simulating {what}, seed {seed} ...")
    try:
        profile = conditions.road(
            road_spec,
            "C" if args.profile is not None else road_class,
            args.length,
            SIM_DX,
            rng,
            taper_m=SIM_TAPER_M,
            measured=measured,
            events_rng=rng,
        )
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    road_t = vehicle.road_to_time(profile, SIM_DX, speed, dt)
    _say(
        False,
        f"driving {car_label} over it at {speed:.4g} m/s ({speed * 3.6:.4g} km/h), dt = {dt * 1e3:g} ms: {road_t.size} samples ...",
    )
    response = vehicle.simulate(car, road_t, dt).sensors()
    signals, dt_rec = conditions.record({k: response[k] for k in sensors}, dt, recorder_spec)
    n = next(iter(signals.values())).size
    if recorder_spec:
        _say(
            False,
            f"recording at {args.rate:g} Hz (anti-alias: 4th-order Butterworth at 0.4 x rate, zero phase): {n} samples ...",
        )
    columns = {"time": np.arange(n) * dt_rec}
    for k in sensors:
        columns[k] = noise.add_noise(signals[k], snr, rng)
    road_t = (
        road_t
        if dt_rec == dt
        else vehicle.road_to_time(profile, SIM_DX, speed, dt_rec, duration=(road_t.size - 1) * dt)
    )
    columns["true_elevation_m"] = road_t
    meta = {
        **({} if args.road_class is None else {"road_class": args.road_class.upper()}),
        "road": what,
        "speed_m_s": repr(speed),
        "snr_db": repr(snr),
        "seed": str(seed),
        "dt_s": repr(dt_rec),
    }
    write_table(args.out, columns, meta)
    noise_txt = (
        "no noise"
        if snr == math.inf
        else f"white noise at {snr:g} dB SNR (against each signal's own power)"
    )
    print(
        f"wrote {args.out}: time (s), {', '.join(f'{s} ({estimators.SENSOR_UNITS[s]})' for s in sensors)} with {noise_txt}, true_elevation_m (m)"
    )
    dt = dt_rec
    length = (road_t.size - 1) * speed * dt
    if length >= recording.MIN_STRETCH_M:
        k0, k1 = recording.grid_range(0.0, length, recording.DX_M, recording.MARGIN_M)
        x = np.arange(k0, k1) * recording.DX_M
        truth = recording.summarise(
            [
                recording.Piece(
                    k0 * recording.DX_M, np.interp(x, np.arange(profile.size) * SIM_DX, profile)
                )
            ],
            recording.DX_M,
        )
        print(
            f"true road over the stretch 'roadest estimate' reports ({x[0]:.1f} to {x[-1]:.1f} m): "
            f"Gd(n0) = {truth['gd_n0'] * 1e6:.4g}e-6 m^3, class {truth['iso_class']}, IRI = {truth['iri_m_per_km']:.2f} m/km"
        )
    else:
        print(
            f"note: 'roadest estimate' needs at least {recording.MIN_STRETCH_M:.0f} m of road; this recording has {length:.1f} m"
        )
    return 0


# ----------------------------------------------------------------------------- entry point


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors in the roadest style (exit status 2)."""

    def error(self, message):  # noqa: D102
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``roadest`` command."""
    parser = _Parser(
        prog="roadest",
        description="Estimate a road profile (ISO 8608 class, IRI per segment) from a vehicle's recorded accelerations, "
        "report a measured profile's IRI, or simulate a recording.",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    def speed_args(p, required: bool, help_extra: str = ""):
        g = p.add_mutually_exclusive_group(required=required)
        g.add_argument("--speed", type=float, metavar="V", help=f"vehicle speed, m/s{help_extra}")
        g.add_argument(
            "--speed-kmh", type=float, metavar="V", help=f"vehicle speed, km/h{help_extra}"
        )

    def segment_args(p):
        p.add_argument(
            "--segment",
            type=float,
            default=SEGMENT_M,
            metavar="L",
            help=f"segment length in --segment-unit (default: {SEGMENT_M:g})",
        )
        p.add_argument(
            "--segment-unit",
            default="m",
            metavar="UNIT",
            help="m or mi (e.g. --segment 0.1 --segment-unit mi for 0.1-mile lots; default: m)",
        )

    def report_args(p, plot_help: str):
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

    e = sub.add_parser(
        "estimate",
        help="estimate the road from a recording",
        description="Estimate the road profile from a recording (CSV or Parquet: time in s, a1 in m/s^2, optionally a2 "
        "in m/s^2 and deflection in m; the speed as a speed (m/s) or speed_kmh column, as lat/lon positions, or as "
        f"--speed/--speed-kmh), then report Gd(n0), the ISO 8608 class and the IRI per segment, leaving out {MARGIN_M:.0f} m "
        "at each end of every stretch between stops.",
    )
    e.add_argument("recording", metavar="RECORDING", help="recording file, .csv or .parquet")
    speed_args(e, False, " (constant; only when the recording has no speed column)")
    e.add_argument(
        "--estimator",
        default=DEFAULT_ESTIMATOR,
        help="blind estimator (default: {}, which identifies the vehicle; known: {})".format(
            DEFAULT_ESTIMATOR, ", ".join(n for n in estimators.NAMES if not estimators.is_oracle(n))
        ),
    )
    e.add_argument(
        "--car",
        metavar="car.yaml",
        help="YAML with m1, m2 (kg), k1, k2 (N/m), c1 (N s/m) of the vehicle, optionally c2 (N s/m), damper_ratio, k3 (N/m^3), bump_stop_m (m), k_bump (N/m), lift_off (default: the paper's car)",
    )
    segment_args(e)
    e.add_argument(
        "--out",
        metavar="profile.csv",
        help="write the estimated profile (distance_m, elevation_m, reported) to a .csv or .parquet file",
    )
    report_args(e, "save a plot of the profile and the IRI per segment (.png, .pdf or .svg)")
    e.set_defaults(func=cmd_estimate)

    r = sub.add_parser(
        "iri",
        help="IRI per segment and ISO 8608 class of a measured profile",
        description="Report the IRI (ASTM E1926) per segment, Gd(n0) and the ISO 8608 class of a measured profile: "
        "CSV or Parquet with distance_m, elevation_m (other units: distance_ft, elevation_mm, ...), or ERD.",
    )
    r.add_argument("profile", metavar="PROFILE", help="profile file, .csv, .parquet or .erd")
    r.add_argument(
        "--channel",
        metavar="N|NAME",
        help="ERD channel, by number from 1 or by name (default: the first)",
    )
    segment_args(r)
    report_args(
        r, "save a plot of the profile, the IRI per segment and the PSD against the ISO classes"
    )
    r.set_defaults(func=cmd_iri)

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
    speed_args(s, True)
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
    s.set_defaults(func=cmd_simulate)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the ``roadest`` command; returns the exit status (0 ok, 1 bad input, 2 usage)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except CLIError as exc:
        print(f"roadest: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("roadest: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
