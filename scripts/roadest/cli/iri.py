"""``roadest iri``: the IRI per segment, Gd(n0) and ISO 8608 class of a measured profile.

The profile is read by :func:`roadest.profile_files.read_profile` and reported by
:func:`roadest.drive.profile_report`; this module prints the report and writes its files.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from .. import drive, profile_files
from . import _common as c
from ._common import CLIError


def add_parser(sub) -> argparse.ArgumentParser:
    """Add the ``iri`` command to the subparsers ``sub``."""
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
    c.add_segment_args(r)
    c.add_report_args(
        r, "save a plot of the profile, the IRI per segment and the PSD against the ISO classes"
    )
    r.set_defaults(func=run)
    return r


def read_report(args) -> drive.ProfileReport:
    """Read ``args.profile`` and report it (CLIError if it cannot be read or used)."""
    try:
        distance, elevation, meta = profile_files.read_profile(args.profile, args.channel)
        return drive.profile_report(
            distance,
            elevation,
            args.segment,
            args.segment_unit,
            source=str(args.profile),
            meta=meta,
        )
    except ValueError as exc:
        raise CLIError(str(exc)) from None


def _say_profile(quiet: bool, report: drive.ProfileReport) -> None:
    meta = report.meta
    channel = (
        f", channel {meta['channel']} of {', '.join(meta['channels'])}" if meta["channel"] else ""
    )
    c.say(
        quiet,
        f"  {report.points} points, {report.extent_m:.1f} m ({meta['format']}, distance in "
        f"{meta['distance_unit']}, elevation in {meta['elevation_unit']}{channel}), on a "
        f"{report.dx:.4g} m grid"
        + (
            f"; IRI by the {report.iri_method} method on the points as measured"
            if report.iri_method != "uniform"
            else ""
        ),
    )


def run(args) -> int:
    """Run ``roadest iri`` on parsed arguments; returns the exit status."""
    quiet = args.json
    c.check_outputs(args)
    c.segment_m(args)
    if c.is_geojson(args.report):
        raise CLIError(
            f"--report {args.report}: GeoJSON needs positions, and a profile file has none (write --report segments.csv)"
        )
    c.say(quiet, f"reading {args.profile} ...")
    report = read_report(args)
    _say_profile(quiet, report)
    if args.report:
        c.write_report(args.report, report)
        c.say(quiet, f"wrote {len(report.segments)} segment(s) to {args.report}")
    if args.plot:
        from ..report import plots

        fig = plots.profile_figure(
            report.x, report.y, report.dx, report.segments, report.summary, Path(args.profile).name
        )
        c.save_plot(fig, args.plot)
        c.say(quiet, f"wrote the plot to {args.plot}")
    if args.json:
        print(report.to_json())
        return 0
    print(
        f"Measured profile {args.profile}: {report.summary['length_m']:.1f} m every {report.dx:.4g} m"
    )
    c.print_summary(report.summary)
    c.print_segments(report.segments, args)
    return 0
