"""``roadest compare``: the section-by-section repeatability of several drives, per direction.

Each report is the JSON that ``roadest estimate --sections network.geojson --json`` prints
(saved to a file); :func:`roadest.sections.compare_reports` compares passes in the same
direction of travel (mean IRI, mean absolute difference in % of the mean, correlation per pair
of drives) and reports the differences between opposite directions apart.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from .. import drive, sections
from ._common import CLIError


def add_parser(sub) -> argparse.ArgumentParser:
    """Add the ``compare`` command to the subparsers ``sub``."""
    r = sub.add_parser(
        "compare",
        help="section-by-section repeatability of several drives, per direction of travel",
        description="Compare the IRI per section of several drives of a network: the JSON reports of "
        "'roadest estimate --sections network.geojson --json > drive.json'. Passes are compared "
        "with passes in the same direction of travel (per section and direction: the mean IRI, the "
        "mean absolute difference between drives in %% of the mean; per pair of drives: the "
        "correlation of their IRIs across the sections and directions both drove); the "
        "differences between opposite directions (another wheel path) are reported apart.",
    )
    r.add_argument("reports", metavar="REPORT.json", nargs="+", help="reports of estimate --json")
    r.add_argument("--json", action="store_true", help="print one JSON object and nothing else")
    r.set_defaults(func=run)
    return r


def read_sections_of(path: str) -> list[dict]:
    """The ``sections`` records of a report written by ``estimate --sections ... --json``."""
    p = Path(path)
    if not p.is_file():
        raise CLIError(f"report {path} does not exist")
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise CLIError(
            f"report {path} is not JSON ({exc}); write it with estimate --json"
        ) from None
    recs = doc.get("sections") if isinstance(doc, dict) else None
    if not isinstance(recs, list):
        raise CLIError(
            f"report {path} has no sections: write it with roadest estimate RECORDING --sections "
            "network.geojson --json"
        )
    bad = [i for i, r in enumerate(recs) if not isinstance(r, dict) or "id" not in r]
    if bad:
        raise CLIError(f"report {path}: section record {bad[0]} has no 'id'")
    return recs


def comparison(paths: list[str]) -> dict:
    """:func:`roadest.sections.compare_reports` of the reports, JSON-ready (pairs as
    ``{"drives": [i, j], "reports": [...], "correlation": r}``)."""
    if len(paths) < 2:
        raise CLIError(f"compare needs at least two reports, got {len(paths)}")
    result = sections.compare_reports([read_sections_of(p) for p in paths])
    return drive.json_ready(
        {
            "reports": list(paths),
            "sections": [
                {"id": sid, "direction": d, **v} for (sid, d), v in result["sections"].items()
            ],
            "mad_pct": result["mad_pct"],
            "opposite": [{"id": sid, **v} for sid, v in result["opposite"].items()],
            "opposite_mad_pct": result["opposite_mad_pct"],
            "correlation": [
                {"drives": [i, j], "reports": [paths[i], paths[j]], "correlation": r}
                for (i, j), r in result["correlation"].items()
            ],
        }
    )


def run(args) -> int:
    """Run ``roadest compare`` on parsed arguments; returns the exit status."""
    out = comparison(args.reports)
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"Repeatability of {len(args.reports)} drives, section by section, same direction:")
    if not out["sections"]:
        print("  no section has an IRI in two drives or more in the same direction")
    else:
        width = max(8, *(len(str(s["id"])) for s in out["sections"]))
        print(f"  {'id':<{width}}  dir  drives  mean IRI m/km  mean abs. difference % of mean")
        for s in out["sections"]:
            d = "-" if s["direction"] is None else f"{s['direction']:+d}"
            print(
                f"  {str(s['id']):<{width}}  {d:>3}  {s['n']:6d}  {s['mean']:13.2f}  "
                f"{s['mad_pct']:8.1f}"
            )
        print(
            f"  mean over {len(out['sections'])} section(s) and direction(s): {out['mad_pct']:.1f} %"
        )
        for pair in out["correlation"]:
            r = pair["correlation"]
            a, b = pair["reports"]
            print(
                f"  correlation across sections, {a} and {b}: "
                + ("- (fewer than three sections in common)" if r is None else f"{r:.3f}")
            )
    if out["opposite"]:
        print("Opposite directions (+1 against -1, any drives), reported apart:")
        width = max(8, *(len(str(s["id"])) for s in out["opposite"]))
        print(f"  {'id':<{width}}  pairs  mean IRI m/km  mean abs. difference % of mean")
        for s in out["opposite"]:
            print(f"  {str(s['id']):<{width}}  {s['n']:5d}  {s['mean']:13.2f}  {s['mad_pct']:8.1f}")
        print(f"  mean over {len(out['opposite'])} section(s): {out['opposite_mad_pct']:.1f} %")
    return 0
