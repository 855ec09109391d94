"""The ``roadest`` console command: one module per command (``estimate``, ``iri``,
``simulate``, ``compare``, ``calibrate``), each with ``add_parser(subparsers)`` and
``run(args)``; :mod:`~roadest.cli._common` holds what they share. Bad input gives one line
``roadest: error: ...`` on stderr, exit status 1 (2 for usage errors), and writes nothing.
docs/cli.md is the guide.
"""

from __future__ import annotations

import sys

from .. import __version__, recording, units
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
    parser.add_argument("--version", action="version", version=f"roadest {__version__}")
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
