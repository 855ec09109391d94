"""The survey's stages, one function per workflow rule, from files to files (the rules in
workflow/survey/ call these and nothing else)."""

from __future__ import annotations

import contextlib
import functools
import json
import sys
from pathlib import Path

from .. import geo, sections
from ..artifact_files import atomic_path
from . import aggregate, estimate, match, network, outputs

PROFILE, SEGMENTS, MATCHES = "survey_profile", "survey_segments", "survey_matches"
"""The stages of the per-drive artifacts (their ``roadest.stage``)."""


@contextlib.contextmanager
def logged(path: str):
    """Send stdout and stderr to the rule's log file for the block."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    with (
        open(path, "w", encoding="utf-8") as fh,
        contextlib.redirect_stdout(fh),
        contextlib.redirect_stderr(fh),
    ):
        yield
        sys.stdout.flush()


def profile(drive_path: str, calibration: str | None, out: str, drive_id: str, car: str) -> None:
    """Estimate one drive's profile with positions (:func:`estimate.estimate_profile`)."""
    frame, meta = estimate.estimate_profile(drive_path, calibration)
    meta.update(car=car, source=drive_path)
    estimate.write(frame, out, PROFILE, drive_id, meta)
    print(f"{drive_id}: {len(frame)} points, {meta['length_m']:.0f} m, {meta['estimator']}"
          + ("" if meta["calibrated"] else " (uncalibrated)"))  # fmt: skip


def segments(profile_path: str, out: str, segment_m: float) -> None:
    """One drive's fixed-length segments."""
    frame, meta = estimate.read(profile_path, PROFILE)
    seg = estimate.segments_table(frame, meta, segment_m)
    estimate.write(seg, out, SEGMENTS, meta["drive"], {"segment_m": segment_m, "car": meta["car"]})


def built_network(
    profile_paths: list[str], out: str, near_out: str, section_m: float, tolerance_m: float
) -> None:
    """The network from the drives' tracks (:func:`network.network_from_tracks`), in the order
    of ``profile_paths``, and ``near_out``: JSON of each drive's digest of the sections near its
    track (:func:`network.near_sections`)."""
    tracks = {}
    for p in profile_paths:
        frame, meta = estimate.read(p, PROFILE)
        tracks[meta["drive"]] = frame
    net = network.network_from_tracks(tracks, section_m, tolerance_m)
    near = network.near_sections(net, tracks, tolerance_m)
    geo.write_network(net, out)
    with atomic_path(near_out) as tmp:
        Path(tmp).write_text(json.dumps({"near": near}, indent=1), encoding="utf-8")
    print(f"{len(net)} sections on {net['road'].nunique()} roads from {len(tracks)} drives")


def near_digests(path: str) -> dict:
    """Drive id -> digest of the sections near its track, from :func:`built_network`'s JSON
    (read once per file version: the workflow asks per drive)."""
    st = Path(path).stat()
    return _near_digests(str(path), st.st_mtime_ns, st.st_size)


@functools.lru_cache(maxsize=4)
def _near_digests(path: str, mtime_ns: int, size: int) -> dict:
    return json.loads(Path(path).read_text(encoding="utf-8"))["near"]


def matches(profile_path: str, network_path: str, out: str, tolerance_m: float) -> None:
    """One drive's passes over the network."""
    frame, meta = estimate.read(profile_path, PROFILE)
    net = match.near(sections.read_sections(network_path), frame, tolerance_m)
    m = match.match_passes(frame, meta, net, tolerance_m)
    estimate.write(
        m, out, MATCHES, meta["drive"], {"car": meta["car"], "calibrated": meta["calibrated"]}
    )
    print(f"{meta['drive']}: {len(m)} matched runs over {m['id'].nunique()} sections")


def network_table(
    network_path: str,
    match_paths: list[str],
    stem: str,
    min_coverage: float = aggregate.MIN_PASS_COVERAGE,
) -> dict:
    """The network table and its maps; ``stem``.json says which drives touched no section."""
    net = geo.read_network(network_path)
    found, drives = {}, {}
    for p in match_paths:
        m, meta = estimate.read(p, MATCHES)
        found[meta["drive"]] = m
        drives[meta["drive"]] = {"car": meta["car"], "calibrated": bool(meta["calibrated"])}
    table = aggregate.network_table(net, found, drives, min_coverage)
    paths = outputs.write_all(net, table, stem)
    untouched = sorted(d for d, m in found.items() if m.empty)
    summary = {
        "sections": int(len(net)),
        "records": int(len(table)),
        "driven": int((table["passes"] > 0).sum()),
        "drives": sorted(found),
        "drives_touching_no_section": untouched,
        "pass_rel_sd": table.attrs["pass_rel_sd"],
        "pass_rel_sd_df": table.attrs["pass_rel_sd_df"],
        **aggregate.direction_spreads(table),
        "outputs": paths,
    }
    with atomic_path(f"{stem}.json") as tmp:
        Path(tmp).write_text(json.dumps(summary, indent=1), encoding="utf-8")
    for d in untouched:
        print(f"note: drive {d} touches no section of {network_path}")
    return summary
