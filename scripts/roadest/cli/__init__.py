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

Modules: one per command (:mod:`~roadest.cli.estimate`, :mod:`~roadest.cli.iri`,
:mod:`~roadest.cli.simulate`), each adding its own subparser (``add_parser``) and running it
(``run``), and :mod:`~roadest.cli._common` for the options, input and output files, errors
and printing they share. The reports themselves are the library's (:mod:`roadest.drive`),
the plots :mod:`roadest.report.plots`'s.
"""

from __future__ import annotations

import sys

from .. import recording, units
from . import calibrate, compare, estimate, iri, simulate, survey
from ._common import CLIError, Parser, load_car
from .estimate import DEFAULT_ESTIMATOR, read_recording

MARGIN_M = recording.MARGIN_M
"""Distance dropped at each end of every stretch before Gd(n0) and IRI are computed, m (as the study's margin_m)."""
FIT_BAND = units.BAND
"""Spatial band of the Gd(n0) fit, cycles/m (:data:`roadest.units.BAND`)."""
SEGMENT_M = recording.SEGMENT_M
"""Default IRI reporting segment, m."""
MIN_STRETCH_M = recording.MIN_CENTRAL_M
"""Shortest reported part of a stretch, m (a stretch needs 2 MARGIN_M + MIN_STRETCH_M)."""
COMMANDS = (estimate, iri, simulate, compare, calibrate, survey)
"""The command modules, each with ``add_parser(subparsers)`` and ``run(args)``."""


def build_parser() -> Parser:
    """The argument parser of the ``roadest`` command (one subparser per command)."""
    parser = Parser(
        prog="roadest",
        description="Estimate a road profile (ISO 8608 class, IRI per segment) from a vehicle's recorded accelerations, "
        "report a measured profile's IRI, or simulate a recording.",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    for command in COMMANDS:
        command.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the ``roadest`` command; returns the exit status (0 ok, 1 bad input, 2 usage)."""
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except CLIError as exc:
        print(f"roadest: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("roadest: interrupted", file=sys.stderr)
        return 130


__all__ = [
    "COMMANDS",
    "DEFAULT_ESTIMATOR",
    "FIT_BAND",
    "MARGIN_M",
    "MIN_STRETCH_M",
    "SEGMENT_M",
    "CLIError",
    "build_parser",
    "load_car",
    "main",
    "read_recording",
]
