"""Measure what ``roadest`` gives on real phone drives, through the ``roadest`` command.

The drives are phyphox exports (``Accelerometer.csv`` with gravity, ``Location.csv`` at about
1 Hz; tests/data/phyphox-gyor/README.md), with no measured profile: what can be checked is
what a user expects of them. Every estimate here is ``roadest.cli.main([...])`` with the
default estimator (a phone's a1 alone: ``wiener``, confined to the road's band) unless said.

``same street``
    A run that drives part of its route twice (q1_00, q2_01): the two passes are found from
    the fixes (a fix within ``NEAR_M`` of a fix at least ``APART_S`` later; the first pass is
    the longest run of such fixes, the second runs over the later fixes they meet); a network
    is cut from the first pass's track (its fixes, ``TRIM_M`` left off each end, 100 m
    LineStrings with ids); the export is cut in time between the passes into two exports (the
    lines of each file whose time lies in the window, as written); each is estimated with
    ``--sections`` and the two reports compared with ``roadest compare``: the mean absolute
    IRI difference per section in % of the mean, and the sections each pass covered.
``rate halved``
    The export averaged in pairs of acceleration rows (time, x, y, z: a logger at half the
    rate with a two-sample anti-alias mean), written as a plain CSV with ``lat``, ``lon`` and
    ``speed`` (the original's fixes as roadest reads them, put on the averaged times); the IRI
    per 100 m against the original's: mean |difference| / original's IRI, over the segments
    unflagged in both.
``pair gain``
    What the pair-mean itself does to a recording, model-free of the rate: the export's
    acceleration rows replaced by the mean of each row and the one before (the two-sample
    mean's gain ``|cos(pi f dt)|``, 0.81 at 20 Hz from 99.6 Hz, without the halved rate, its
    aliasing or its resampling), estimated at the original rate and compared as ``rate
    halved``. What it gives is the part of the ``rate halved`` difference that lies in the two
    recordings themselves, not in the estimate's dependence on the rate.
``rate alone``
    The ``rate halved`` export against the ``pair gain`` one instead of the original: the
    same two-sample means at 49.8 Hz and at 99.6 Hz, so that what differs is the rate (and
    what the halved rate folds down from above 24.9 Hz), not the recording's content.
``labels``
    The whole drive's IRI of each run: the good route (q1) against the damaged (q2, q3).
``car``
    ``--estimator adaptive``: per stretch, the identified body frequency, damping ratio and
    m1 / nominal against ``roadest.vehicle.PHYSICAL_RANGES``, or the fallback on a bound.

Usage::

    PYTHONPATH=scripts .venv/bin/python experiments/real_drives.py [FOLDER]

(default: the whole drives shipped in tests/data/phyphox-gyor-whole; folders or zips of the
runs). tests/test_real.py runs the
same functions on the repository's cut copies.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import sys
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd

from roadest import cli, logger_files, sections, vehicle

WHOLE_DRIVES = Path(__file__).resolve().parents[1] / "tests" / "data" / "phyphox-gyor-whole"
"""The five whole phyphox drives, as zips of their export folders."""
NEAR_M = 15.0
"""A fix within this of a later fix is on the same street, m (the matcher's tolerance)."""
APART_S = 60.0
"""...when the later fix is at least this much later, s (not the next few fixes)."""
RUN_GAP_S = 10.0
"""The first pass is the longest run of such fixes with none missing for longer than this, s."""
MAX_ACCURACY_M = logger_files.MAX_ACCURACY_M
"""Fixes with a worse horizontal accuracy are left out, as the reader does, m."""
TRIM_M = 30.0
"""Track left off each end of the first pass before cutting sections, m (beyond the 20 m an
estimate leaves out at each end of a stretch)."""
SECTION_M = 100.0
"""Length of the sections cut from the first pass, m."""
ACC = "Accelerometer.csv"
LOC = "Location.csv"
LOC_NAMES = ["t", "lat", "lon", "height", "speed", "direction", "accuracy", "v_accuracy"]


def run_cli(argv: list) -> dict:
    """``roadest.cli.main(argv + ['--json'])``'s JSON; RuntimeError on a non-zero status."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = cli.main([str(a) for a in argv] + ["--json"])
    if status != 0:
        raise RuntimeError(f"roadest {' '.join(map(str, argv))}: {err.getvalue().strip()}")
    return json.loads(out.getvalue())


def export_lines(path: Path) -> dict[str, list[str]]:
    """The lines of ``Accelerometer.csv`` and ``Location.csv`` of a phyphox export (folder or
    zip), as written (header first)."""
    path = Path(path)
    if path.is_dir():
        texts = {n: (path / n).read_text(encoding="utf-8") for n in (ACC, LOC)}
    else:
        with zipfile.ZipFile(path) as z:
            names = {Path(n).name: n for n in z.namelist()}
            texts = {n: z.read(names[n]).decode("utf-8") for n in (ACC, LOC)}
    return {n: t.splitlines() for n, t in texts.items()}


def table(lines: list[str], names: list[str] | None = None) -> pd.DataFrame:
    """A phyphox CSV's lines as a table (its own header, or ``names``)."""
    df = pd.read_csv(io.StringIO("\n".join(lines)))
    if names is not None:
        df.columns = names
    return df


def fixes(lines: dict) -> pd.DataFrame:
    """The fixes of an export with a value and a horizontal accuracy of ``MAX_ACCURACY_M``
    or better, in time order (columns :data:`LOC_NAMES`)."""
    loc = table(lines[LOC], LOC_NAMES)
    ok = np.isfinite(loc["lat"]) & np.isfinite(loc["lon"]) & (loc["accuracy"] <= MAX_ACCURACY_M)
    return loc[ok].sort_values("t").reset_index(drop=True)


def passes(loc: pd.DataFrame) -> tuple[tuple[float, float], tuple[float, float]] | None:
    """The time windows (s, the export's clock) of the first and second pass over the street
    a run drives twice, or None if it drives none twice (see the module docstring)."""
    x, y = sections.local_xy(loc["lat"], loc["lon"], loc["lat"].mean(), loc["lon"].mean())
    t = loc["t"].to_numpy()
    near = np.hypot(x[:, None] - x[None], y[:, None] - y[None]) <= NEAR_M
    meets = near & (t[None] - t[:, None] >= APART_S)
    first = np.flatnonzero(meets.any(axis=1))
    if first.size == 0:
        return None
    # the longest run of such fixes (none missing for more than RUN_GAP_S): one street
    cut = np.flatnonzero(np.diff(t[first]) > RUN_GAP_S)
    lo, hi = max(zip(np.r_[0, cut + 1], np.r_[cut, first.size - 1]), key=lambda r: r[1] - r[0])
    a0, a1 = t[first[lo]], t[first[hi]]
    inside = (t >= a0) & (t <= a1)
    second = np.flatnonzero((meets & inside[:, None]).any(axis=0) & (t > a1))
    return (float(a0), float(a1)), (float(t[second[0]]), float(t[second[-1]]))


def network(loc: pd.DataFrame, window: tuple[float, float]) -> dict:
    """A GeoJSON FeatureCollection of :data:`SECTION_M` LineStrings cut from the track of the
    fixes in ``window`` (distance along the fixes; :data:`TRIM_M` off each end; the last
    piece shorter than a section dropped). Ids ``s00``, ``s01`` ... in driving order."""
    f = loc[(loc["t"] >= window[0]) & (loc["t"] <= window[1])]
    lat, lon = f["lat"].to_numpy(), f["lon"].to_numpy()
    x, y = sections.local_xy(lat, lon, lat.mean(), lon.mean())
    step = np.hypot(np.diff(x), np.diff(y))
    keep = np.r_[True, step > 1.0]  # a car standing still: one vertex
    lat, lon, x, y = lat[keep], lon[keep], x[keep], y[keep]
    d = np.r_[0.0, np.cumsum(np.hypot(np.diff(x), np.diff(y)))]
    feats = []
    ends = np.arange(TRIM_M, d[-1] - TRIM_M - SECTION_M + 1e-9, SECTION_M)
    for k, lo in enumerate(ends):
        hi = lo + SECTION_M
        inner = np.flatnonzero((d > lo) & (d < hi))
        coords = (
            [[float(np.interp(lo, d, lon)), float(np.interp(lo, d, lat))]]
            + [[float(lon[i]), float(lat[i])] for i in inner]
            + [[float(np.interp(hi, d, lon)), float(np.interp(hi, d, lat))]]
        )
        feats.append(
            {
                "type": "Feature",
                "properties": {"id": f"s{k:02d}"},
                "geometry": {"type": "LineString", "coordinates": coords},
            }
        )
    return {"type": "FeatureCollection", "features": feats}


def cut_export(lines: dict, dest: Path, lo: float, hi: float) -> Path:
    """A phyphox export folder ``dest`` holding the lines of each file whose time (first
    field) lies in [lo, hi] s, as written (the header kept)."""
    dest.mkdir(parents=True, exist_ok=True)
    for name, ls in lines.items():
        body = [s for s in ls[1:] if s.strip() and lo <= float(s.split(",")[0]) <= hi]
        (dest / name).write_text("\n".join([ls[0], *body]), encoding="utf-8")
    return dest


def halved_csv(export: Path, dest: Path) -> Path:
    """The export averaged in pairs of acceleration rows, as a plain CSV ``time, ax, ay, az,
    lat, lon, speed`` (s, m/s^2, degrees, m/s): the positions and speed as roadest reads the
    original (:func:`roadest.logger_files.read_recording`), put on the averaged times."""
    acc = table(export_lines(export)[ACC], ["t", "ax", "ay", "az"])
    n = acc.shape[0] // 2 * 2
    pairs = acc.iloc[:n].to_numpy().reshape(-1, 2, 4).mean(axis=1)
    out = pd.DataFrame(pairs, columns=["time", "ax", "ay", "az"])
    read, _ = logger_files.read_recording(export)
    t_read = read["time"].to_numpy() + acc["t"].iloc[0]  # the reader starts its clock at 0
    for col in ("lat", "lon", "speed"):
        out[col] = np.interp(out["time"], t_read, read[col].to_numpy())
    out.to_csv(dest, index=False, float_format="%.9g")
    return dest


# ----------------------------------------------------------------------------- measurements


def same_street(export: Path, work: Path) -> dict:
    """Both passes of a run over the street it drives twice, per section (module docstring).

    Returns
    -------
    dict
        ``passes`` (the two windows, s), ``sections`` (how many cut), ``covered`` (per pass,
        the ids of the sections covered 90 % or more), ``iri`` (per pass, id -> m/km),
        ``mad_pct`` (``roadest compare``'s mean over the sections of the opposite-direction
        differences: the passes drive the street both ways), ``compare`` (its JSON).
    """
    lines = export_lines(export)
    loc = fixes(lines)
    found = passes(loc)
    if found is None:
        raise ValueError(f"{export} drives no street twice")
    (a0, a1), (b0, b1) = found
    net = work / "network.geojson"
    doc = network(loc, (a0, a1))
    net.write_text(json.dumps(doc), encoding="utf-8")
    split = (a1 + b0) / 2
    t_first = float(lines[ACC][1].split(",")[0])
    drives = [
        cut_export(lines, work / "first", t_first, split),
        cut_export(lines, work / "second", split, np.inf),
    ]
    reports = []
    for i, d in enumerate(drives):
        rep = run_cli(["estimate", d, "--sections", net])
        (work / f"pass{i}.json").write_text(json.dumps(rep), encoding="utf-8")
        reports.append(rep)
    cmp = run_cli(["compare", work / "pass0.json", work / "pass1.json"])
    return {
        "passes": found,
        "sections": len(doc["features"]),
        "covered": [[s["id"] for s in r["sections"] if not s["flag"]] for r in reports],
        "iri": [{s["id"]: s["iri_m_per_km"] for s in r["sections"]} for r in reports],
        "mad_pct": cmp["opposite_mad_pct"],
        "compare": cmp,
    }


def paired_segments(a: dict, b: dict, tol_m: float = 1.0) -> list[tuple[float, float]]:
    """IRIs (m/km) of the segments of reports ``a`` and ``b`` starting within ``tol_m`` of
    each other, unflagged in both."""
    pairs = []
    for sa in a["segments"]:
        for sb in b["segments"]:
            if abs(sa["start_m"] - sb["start_m"]) <= tol_m and not (sa["flag"] or sb["flag"]):
                pairs.append((sa["iri_m_per_km"], sb["iri_m_per_km"]))
    return pairs


def rate_halved(
    export: Path, work: Path, original: dict | None = None, half: dict | None = None
) -> dict:
    """The IRI per 100 m of the export at its rate and averaged in pairs of rows.

    ``original`` and ``half``, when given, are the reports of the export and of
    :func:`halved_csv`'s copy of it (``run_cli(["estimate", ...])``), made once for several
    comparisons.

    Returns
    -------
    dict
        ``rates`` (Hz, original and halved, as read), ``segments`` (paired), ``mean_pct``
        and ``max_pct`` (of |halved - original| / original per segment), ``whole_pct``
        (the whole drive's IRI, halved against original).
    """
    original = original or run_cli(["estimate", export])
    half = half or run_cli(["estimate", halved_csv(export, work / f"{Path(export).stem}_half.csv")])
    return compared(original, half)


def compared(original: dict, other: dict) -> dict:
    """Two reports of the same drive compared per 100 m segment (:func:`rate_halved`'s keys)."""
    pairs = np.array(paired_segments(original, other))
    rel = 100.0 * np.abs(pairs[:, 1] - pairs[:, 0]) / pairs[:, 0]
    return {
        "rates": (original["recording"]["rate_hz"], other["recording"]["rate_hz"]),
        "segments": len(pairs),
        "mean_pct": float(np.mean(rel)),
        "max_pct": float(np.max(rel)),
        "whole_pct": 100.0
        * abs(other["iri_m_per_km"] - original["iri_m_per_km"])
        / original["iri_m_per_km"],
    }


def pair_mean_csv(export: Path, dest: Path) -> Path:
    """The export with each acceleration row replaced by its mean with the row before, at the
    original rate, as a plain CSV like :func:`halved_csv` (the first row dropped)."""
    acc = table(export_lines(export)[ACC], ["t", "ax", "ay", "az"]).to_numpy()
    out = pd.DataFrame(0.5 * (acc[1:] + acc[:-1]), columns=["time", "ax", "ay", "az"])
    read, _ = logger_files.read_recording(export)
    t_read = read["time"].to_numpy() + acc[0, 0]  # the reader starts its clock at 0
    for col in ("lat", "lon", "speed"):
        out[col] = np.interp(out["time"], t_read, read[col].to_numpy())
    out.to_csv(dest, index=False, float_format="%.9g")
    return dest


def _paired(export: Path, work: Path) -> dict:
    """The report of :func:`pair_mean_csv`'s copy of the export."""
    return run_cli(["estimate", pair_mean_csv(export, work / f"{Path(export).stem}_pair.csv")])


def pair_gain(
    export: Path, work: Path, original: dict | None = None, paired: dict | None = None
) -> dict:
    """The IRI per 100 m of the export with only the pair-mean's gain applied (module
    docstring, ``pair gain``), against the export's; keys as :func:`rate_halved`, whose
    ``original`` this takes, and ``paired`` the report of :func:`pair_mean_csv`'s copy."""
    original = original or run_cli(["estimate", export])
    return compared(original, paired or _paired(export, work))


def rate_alone(
    export: Path, work: Path, paired: dict | None = None, half: dict | None = None
) -> dict:
    """The export averaged in pairs of rows at half the rate (:func:`halved_csv`) against the
    same means at the original rate (:func:`pair_mean_csv`): module docstring, ``rate
    alone``; keys, ``paired`` and ``half`` as :func:`pair_gain` and :func:`rate_halved`."""
    return rate_halved(export, work, paired or _paired(export, work), half)


def car_check(report: dict, car: vehicle.QuarterCar = vehicle.PAPER_CAR) -> list[dict]:
    """Per stretch of an ``--estimator adaptive`` report: what was identified, whether it is
    a car (:data:`roadest.vehicle.PHYSICAL_RANGES`), or the fallback on a bound."""
    lo_f, hi_f = vehicle.PHYSICAL_RANGES["body_frequency_hz"]
    lo_z, hi_z = vehicle.PHYSICAL_RANGES["damping_ratio"]
    lo_m, hi_m = vehicle.PHYSICAL_RANGES["m1_over_nominal"]
    out = []
    for st in report["stretches"]:
        ident = st.get("identified") or {}
        if not ident:
            continue
        f, z, m = ident["body_frequency_hz"], ident["damping_ratio"], ident["m1"] / car.m1
        out.append(
            {
                "start_m": st["start_m"],
                "end_m": st["end_m"],
                "band_speed_m_s": st["band_speed_m_s"],
                "at_bound": bool(st.get("at_bound")),
                "bound": st.get("bound"),
                "fallback": st.get("fallback"),
                "m1": ident["m1"],
                "body_frequency_hz": f,
                "damping_ratio": z,
                "physical": bool(lo_f <= f <= hi_f and lo_z <= z <= hi_z and lo_m <= m <= hi_m),
            }
        )
    return out


def spread_pct(values) -> float:
    """Largest relative distance of the values from their median, %."""
    v = np.asarray(values, dtype=float)
    med = float(np.median(v))
    return 100.0 * float(np.max(np.abs(v - med))) / med


def runs_in(folder: Path) -> dict[str, Path]:
    """The runs of a phyphox-gyor folder: name -> export (folder or zip)."""
    out = {}
    for p in sorted(Path(folder).iterdir()):
        if p.is_dir() and (p / ACC).is_file():
            out[p.name] = p
        elif p.suffix == ".zip":
            out[p.stem] = p
    return out


def runs_from_args(argv: list[str] | None, description: str) -> dict[str, Path]:
    """The runs of the folder named on the command line (default: the shipped whole drives)."""
    p = argparse.ArgumentParser(description=description)
    p.add_argument("folder", nargs="?", default=str(WHOLE_DRIVES))
    args = p.parse_args(argv)
    return runs_in(Path(args.folder))


def main(argv: list[str] | None = None) -> int:
    runs = runs_from_args(argv, __doc__.splitlines()[0])
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        defaults = {name: run_cli(["estimate", e]) for name, e in runs.items()}
        print("labels: whole drive's IRI (default estimator), m/km")
        for name, r in defaults.items():
            print(f"  {name}: {r['iri_m_per_km']:.2f} ({r['reported_m']:.0f} m reported)")
        for name in runs:
            (work / name).mkdir()
        for title, compare in (
            ("rate halved: |IRI(half) - IRI| / IRI", rate_halved),
            ("pair gain: the pair-mean's gain alone, at the original rate", pair_gain),
            ("rate alone: the pair means at 49.8 Hz against at 99.6 Hz", lambda e, w, r: rate_alone(e, w)),
        ):  # fmt: skip
            print(f"{title}, per 100 m, mean / max %; whole drive %")
            for name, e in runs.items():
                h = compare(e, work / name, defaults[name])
                print(
                    f"  {name}: {h['rates'][0]:.4g} -> {h['rates'][1]:.4g} Hz, {h['segments']} "
                    f"segments: {h['mean_pct']:.1f} / {h['max_pct']:.1f} %; "
                    f"whole {h['whole_pct']:.1f} %"
                )
        print("same street: two passes, mean |IRI difference| per section, % of the mean")
        for name, e in runs.items():
            if passes(fixes(export_lines(e))) is None:
                continue
            (work / f"street_{name}").mkdir()
            s = same_street(e, work / f"street_{name}")
            (a0, a1), (b0, b1) = s["passes"]
            print(
                f"  {name}: passes {a0:.0f}-{a1:.0f} s and {b0:.0f}-{b1:.0f} s, {s['sections']} "
                f"sections, covered {len(s['covered'][0])} / {len(s['covered'][1])}: "
                f"{s['mad_pct']:.1f} %"
            )
            for sid in s["iri"][0]:
                a, b = s["iri"][0][sid], s["iri"][1].get(sid)
                print(f"    {sid}: {a:.2f} / {b if b is None else round(b, 2)} m/km")
        print("car: --estimator adaptive, per stretch")
        found = []
        for name, e in runs.items():
            for st in car_check(run_cli(["estimate", e, "--estimator", "adaptive"])):
                found.append(st)
                print(
                    f"  {name} {st['start_m']:.0f}-{st['end_m']:.0f} m (band speed "
                    f"{st['band_speed_m_s']:.3g} m/s): "
                    + (
                        f"bound {st['bound']}, fallback {st['fallback']}"
                        if st["at_bound"]
                        else f"m1 {st['m1']:.0f} kg, {st['body_frequency_hz']:.3g} Hz, "
                        f"zeta {st['damping_ratio']:.3g}"
                    )
                    + ("" if st["physical"] else " NOT PHYSICAL")
                )
        for key in ("m1", "body_frequency_hz", "damping_ratio"):
            ident = [s[key] for s in found if not s["at_bound"]]
            every = [s[key] for s in found]
            print(
                f"  spread of {key} about the median: identified {spread_pct(ident):.0f} %, "
                f"with the fallbacks {spread_pct(every):.0f} %"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
