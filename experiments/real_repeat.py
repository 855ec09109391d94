"""Do the two passes over the same street differ in the recording, or only in the estimate?

The "same street" measurement of ``experiments/real_drives.py`` (its module docstring: the
passes found from the fixes, a network of 100 m sections cut from the first pass's track,
the export cut in time between the passes, each estimated with ``roadest estimate
--sections``) gives the IRI per section of each pass. This puts beside it, per section and
pass, what the recording itself holds, with no road or car model in between:

``where``
    Each fix of the pass (horizontal accuracy 20 m or better, as the reader keeps them) is
    projected onto the network's line (the sections joined end to end, chainage from the
    first section's start): chainage and signed offset (m, + left of the line's direction).
    A section's time window is where the pass's chainage (linear between fixes) crosses the
    section's two ends; ``cover`` is the part of the section between the pass's first and
    last fix on the line. ``roadest`` is what ``roadest.sections.match_drive`` matched on
    the same positions (as ``roadest estimate --sections`` does it: points every 0.5 m of
    the drive's speed-integrated distance); ``len`` is the drive distance (from the GPS
    speed, as roadest integrates it) over the section's time window, m (100 m if the speed
    is right).
``how``
    Mean and standard deviation of the GPS speed over the window (m/s); the heading
    (degrees from the line's direction: 0 with it, 180 against it); the mean offset from the
    line (the first pass's fixes are the line's vertices: a lane change shows in the
    second's), the mean stated accuracy (m).
``roughness``
    The phone's ``a1`` as roadest reads it (``roadest.cli.estimate.read_recording``: gravity
    projection, offset removed, uniform grid), over the window: ``raw`` its rms (m/s^2);
    ``band`` its rms after a 4th-order Butterworth band-pass run forwards and backwards
    (``scipy.signal.sosfiltfilt``, over the whole pass, then cut to the window) from v/50 to
    min(v/1, 20) Hz at the pass's mean speed v there (wavelengths 1 to 50 m, the road's
    band roadest confines to); ``proxy`` = ``band`` / sqrt(P(v)), where P(v) is the power a
    linear car (``roadest.vehicle.PAPER_CAR``'s ``a1`` response) draws from an ISO 8608
    road Gd(n) = Gd(n0) (n / n0)^-2 with Gd(n0) = 1e-6 m^3 in that band at speed v: so
    ``proxy`` is the root of the Gd(n0) (in 1e-6 m^3) a linear car at that speed would need
    to read the measured ``band``, and two passes at different speeds compare (the IRI of
    an ISO road goes as the root of Gd(n0)). ``h1``, ``h2``: the same band-passed rms of the
    two horizontal components (the raw acceleration minus its projection on the pass's mean
    gravity; ``h1`` is the one that follows the GPS speed's derivative: longitudinal).
``along``
    The ``band`` rms in 10 m bins of chainage, correlated between the passes at shifts of
    -80 to 80 m: whether the roughness along the street repeats in the recording at all.

Each quantity q is then compared between the passes as ``roadest compare`` compares the IRI:
over the sections both passes have an IRI for, the mean of |q1 - q2| / ((q1 + q2) / 2) in
%, and the Pearson correlation across sections; again over the sections unflagged in both
(covered 90 % or more), and over those of them whose two mean speeds differ by at most
:data:`SAME_SPEED` (``alike``: where no speed scaling is needed). The mean acceleration of
each pass in the phone's axes says whether the phone moved in its holder between them.

``floor`` (simulated, to read the proxy by): on ISO 8608 class B profiles driven by
``PAPER_CAR`` at 13 and 12 m/s, how much the proxy and the IRI differ per 100 m when the same
profile is driven back the other way (the same wheel path), and when the second pass drives
an independent profile of the same class (another lane with the same statistics).

Usage::

    PYTHONPATH=scripts .venv/bin/python experiments/real_repeat.py [PATH/phyphox-gyor]

The cases: ``q2_01`` (whole), ``q1_00`` (the lines with 120 s <= time <= 280 s, as
tests/data/phyphox-gyor's copy), ``q1_00 whole`` (another street).
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

import numpy as np
from scipy import integrate, signal

sys.path.insert(0, str(Path(__file__).resolve().parent))
import real_drives as rd  # noqa: E402  (the same-street measurement itself)

from roadest import sections, vehicle  # noqa: E402
from roadest.cli import estimate as cli_estimate  # noqa: E402

WAVE_M = (1.0, 50.0)
"""Road wavelengths kept by the band-pass, m (roadest.units.ROAD_BAND)."""
TOP_HZ = 20.0
"""Upper edge cap, Hz (what roadest reads a phone to)."""
GD_N0 = 1e-6
"""Gd(n0) of the reference ISO road of the speed scaling, m^3 (n0 = 0.1 cycle/m)."""
N0 = 0.1
BIN_M = 10.0
"""Chainage bin of the along-street roughness, m."""
MAX_SHIFT_M = 80.0
SAME_SPEED = 0.10
"""Sections whose two passes' mean speeds differ by at most this fraction are "alike"."""
CASES = {
    "q2_01": ("q2_01", None),
    "q1_00": ("q1_00", (120.0, 280.0)),
    "q1_00 whole": ("q1_00", None),
}
"""Case -> (run, time window of the lines kept or None)."""


def band_hz(v: float) -> tuple[float, float]:
    """The road's band in time at speed ``v`` (m/s): v / 50 to min(v / 1, 20) Hz."""
    return v / WAVE_M[1], min(v / WAVE_M[0], TOP_HZ)


def bandpass(x: np.ndarray, dt: float, band: tuple[float, float]) -> np.ndarray:
    """4th-order Butterworth band-pass, forwards and backwards (``sosfiltfilt``)."""
    sos = signal.butter(4, band, "bandpass", fs=1.0 / dt, output="sos")
    return signal.sosfiltfilt(sos, x - np.mean(x))


def iso_power(v: float, dt: float, car=vehicle.PAPER_CAR) -> float:
    """Power of a linear car's ``a1`` ((m/s^2)^2) on the ISO road Gd(n0) = :data:`GD_N0`,
    Gd ~ n^-2, at speed ``v`` (m/s), in :func:`band_hz` with the band-pass's gain applied."""
    lo, hi = band_hz(v)
    f = np.geomspace(lo / 4, min(4 * hi, 0.49 / dt), 4000)
    g_road = GD_N0 * (f / v / N0) ** -2 / v  # one-sided PSD in time, m^2/Hz
    sos = signal.butter(4, (lo, hi), "bandpass", fs=1.0 / dt, output="sos")
    _, h = signal.sosfreqz(sos, worN=f, fs=1.0 / dt)
    s = np.abs(vehicle.frequency_response(car, f)["a1"]) ** 2 * np.abs(h) ** 4 * g_road
    return float(integrate.trapezoid(s, f))


def line_xy(secs: list[sections.Section]) -> dict:
    """The network's line (sections joined in order): ``x``, ``y`` (local metres about
    ``origin``, lat/lon degrees), ``ch`` (chainage of each vertex, m) and ``ends`` (the
    chainage at each section's start and end, m)."""
    lat0 = float(np.mean(np.concatenate([s.lat for s in secs])))
    lon0 = float(np.mean(np.concatenate([s.lon for s in secs])))
    xs, ys, ends = [], [], []
    for s in secs:
        x, y = sections.local_xy(s.lat, s.lon, lat0, lon0)
        if xs and np.hypot(x[0] - xs[-1][-1], y[0] - ys[-1][-1]) < 1e-6:
            x, y = x[1:], y[1:]
        xs.append(x)
        ys.append(y)
    x, y = np.concatenate(xs), np.concatenate(ys)
    ch = np.r_[0.0, np.cumsum(np.hypot(np.diff(x), np.diff(y)))]
    start = 0.0
    for s in secs:
        n = sections.section_length(s)
        ends.append((start, start + n))
        start += n
    return {"x": x, "y": y, "ch": ch, "ends": ends, "origin": (lat0, lon0)}


def project(px, py, x, y, ch):
    """Chainage, signed offset (+ left) and distance of points from the polyline (x, y)."""
    dx, dy = np.diff(x), np.diff(y)
    L2 = np.maximum(dx**2 + dy**2, 1e-12)
    t = np.clip(((px[:, None] - x[:-1]) * dx + (py[:, None] - y[:-1]) * dy) / L2, 0, 1)
    ex, ey = x[:-1] + t * dx - px[:, None], y[:-1] + t * dy - py[:, None]
    d = np.hypot(ex, ey)
    k = np.argmin(d, axis=1)
    i = np.arange(px.size)
    cross = dx[k] * (py - y[k]) - dy[k] * (px - x[k])
    seg = np.sqrt(L2[k])
    return ch[k] + t[i, k] * seg, cross / seg, d[i, k], np.degrees(np.arctan2(dx[k], dy[k]))


def horizontal(lines: dict, t_rec: np.ndarray, t0: float, v_fix) -> tuple[np.ndarray, ...]:
    """The two horizontal components of the raw acceleration on the recording's grid
    (export time ``t0 + t_rec``), ``h1`` the one best following d(speed)/dt."""
    acc = rd.table(lines[rd.ACC], ["t", "x", "y", "z"]).drop_duplicates("t")
    xyz = np.stack([np.interp(t0 + t_rec, acc["t"], acc[c]) for c in "xyz"], axis=1)
    u = xyz.mean(axis=0) / np.linalg.norm(xyz.mean(axis=0))
    e1 = np.cross(u, [0.0, 0.0, 1.0] if abs(u[2]) < 0.9 else [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(u, e1)
    h = [xyz @ e1, xyz @ e2]
    dt = float(np.median(np.diff(t_rec)))
    dvdt = np.gradient(v_fix, dt)
    low = [bandpass(c, dt, (0.01, 0.3)) for c in h]
    ang = np.arctan2(np.dot(low[1], dvdt), np.dot(low[0], dvdt))  # longitudinal direction
    lon_ = np.cos(ang) * h[0] + np.sin(ang) * h[1]
    lat_ = -np.sin(ang) * h[0] + np.cos(ang) * h[1]
    return lon_, lat_


def roadest_match(rec, secs) -> dict:
    """Per section id, the drive-distance span (m) ``roadest estimate --sections`` matches
    (``roadest.sections.match_drive`` on points every 0.5 m, as roadest.drive does it)."""
    from roadest import recording

    d = np.append(np.arange(0.0, float(rec.distance[-1]), 0.5), rec.distance[-1])
    lat, lon = rec.fixes.at(recording.time_at_distance(rec.distance, rec.time, d))
    m = sections.match_drive(lat, lon, None, d, secs, 15.0)
    return {
        sid: (min(i.start_m for i in ivs), max(i.end_m for i in ivs), len(ivs))
        for sid, ivs in m.intervals.items()
        if ivs
    }


def chainage_of(fx, line) -> dict:
    """The pass's fixes on the line: time, chainage (made monotone in the pass's direction),
    offset, accuracy, heading relative to the line, degrees."""
    px, py = sections.local_xy(fx["lat"], fx["lon"], *line["origin"])
    c, off, dist, bearing = project(px, py, line["x"], line["y"], line["ch"])
    on = dist <= rd.NEAR_M
    c, off, t = c[on], off[on], fx["t"].to_numpy()[on]
    sign = 1.0 if c[-1] >= c[0] else -1.0
    mono = sign * np.maximum.accumulate(sign * c)
    rel = (fx["direction"].to_numpy()[on] - bearing[on] + 180.0) % 360.0 - 180.0
    return {
        "t": t,
        "c": mono,
        "offset": off,
        "acc": fx["accuracy"].to_numpy()[on],
        "rel": rel,
        "sign": sign,
    }


def pass_sections(folder: Path, window, secs, line, report: dict) -> tuple[dict, dict]:
    """Per section id, what one pass's recording holds there (module docstring), and the
    along-street band rms per :data:`BIN_M` bin."""
    lines = rd.export_lines(folder)
    t0 = float(lines[rd.ACC][1].split(",")[0])
    rec, _ = cli_estimate.read_recording(str(folder))
    a1, dt, te = rec.sensors["a1"], rec.dt, t0 + rec.time
    fx = rd.fixes(lines)
    fx = fx[(fx["t"] >= window[0] - 5) & (fx["t"] <= window[1] + 5)].reset_index(drop=True)
    on = chainage_of(fx, line)
    lon_, lat_ = horizontal(lines, rec.time, t0, rec.speed)
    matched = roadest_match(rec, secs)
    iri = {s["id"]: s for s in report["sections"]}
    cmin, cmax = on["c"].min(), on["c"].max()
    order = np.argsort(on["c"], kind="stable")
    out = {}
    for s, (lo, hi) in zip(secs, line["ends"]):
        a, b = max(lo, cmin), min(hi, cmax)
        if b - a < 20.0:
            continue
        ta, tb = sorted(np.interp([a, b], on["c"][order], on["t"][order]))
        idx = (te >= ta) & (te <= tb)
        v = float(np.mean(rec.speed[idx]))
        band = bandpass(a1, dt, band_hz(v))[idx]
        fsel = (on["t"] >= ta) & (on["t"] <= tb)
        rel = np.radians(on["rel"][fsel])
        d_a, d_b = np.interp([ta, tb], te, rec.distance)
        r = iri.get(s.id, {})
        mt = matched.get(s.id)
        hb = [np.sqrt(np.mean(bandpass(h, dt, band_hz(v))[idx] ** 2)) for h in (lon_, lat_)]
        out[s.id] = {
            "cover": (b - a) / (hi - lo),
            "v": v,
            "v_sd": float(np.std(rec.speed[idx])),
            "heading": float(np.degrees(np.arctan2(np.sin(rel).mean(), np.cos(rel).mean())))
            if rel.size
            else np.nan,
            "offset": float(np.mean(on["offset"][fsel])) if fsel.any() else np.nan,
            "acc": float(np.mean(on["acc"][fsel])) if fsel.any() else np.nan,
            "len": float(d_b - d_a),
            "d": (float(d_a), float(d_b)),
            "roadest": mt,
            "raw": float(np.std(a1[idx])),
            "band": float(np.sqrt(np.mean(band**2))),
            "proxy": float(np.sqrt(np.mean(band**2) / iso_power(v, dt))),
            "h1": float(hb[0]),
            "h2": float(hb[1]),
            "iri": r.get("iri_m_per_km"),
            "covered_m": r.get("covered_m"),
            "flag": r.get("flag_reason"),
        }
    # along the street: band rms per chainage bin at the pass's mean speed on the line
    inside = (te >= on["t"].min()) & (te <= on["t"].max())
    v_all = float(np.mean(rec.speed[inside]))
    band = bandpass(a1, dt, band_hz(v_all))
    c_t = np.interp(te, on["t"], on["c"])
    edges = np.arange(0.0, line["ends"][-1][1] + BIN_M, BIN_M)
    k = np.digitize(c_t, edges) - 1
    along = {}
    for j in range(edges.size - 1):
        sel = inside & (k == j)
        if np.count_nonzero(sel) * dt * v_all >= 0.8 * BIN_M:
            along[j] = float(np.sqrt(np.mean(band[sel] ** 2)))
    return out, along


def differ(a: dict, b: dict, key: str, ids) -> tuple[float, float]:
    """Mean |a - b| / ((a + b) / 2) in % and the correlation of ``key`` over ``ids``."""
    p = np.array([a[i][key] for i in ids], dtype=float)
    q = np.array([b[i][key] for i in ids], dtype=float)
    mad = 100.0 * float(np.mean(np.abs(p - q) / ((p + q) / 2)))
    r = float(np.corrcoef(p, q)[0, 1]) if len(ids) >= 3 else np.nan
    return mad, r


def shifted_r(a: dict, b: dict) -> dict:
    """Correlation of two along-street bin series at shifts of whole bins (m -> r)."""
    out = {}
    n = int(MAX_SHIFT_M / BIN_M)
    for k in range(-n, n + 1):
        common = [j for j in a if j + k in b]
        if len(common) >= 5:
            x = np.array([a[j] for j in common])
            y = np.array([b[j + k] for j in common])
            out[k * BIN_M] = float(np.corrcoef(x, y)[0, 1])
    return out


def repeat_case(export: Path, work: Path, street: dict | None = None) -> dict:
    """The same-street measurement of ``export`` with, per section and pass, the recording's
    own measures (module docstring); ``street``, when given, is ``rd.same_street(export,
    work)`` already made in ``work``."""
    s = street or rd.same_street(export, work)
    secs = sections.read_sections(work / "network.geojson")
    line = line_xy(secs)
    per, along = [], []
    for i, folder in enumerate(("first", "second")):
        rep = json.loads((work / f"pass{i}.json").read_text(encoding="utf-8"))
        p, a = pass_sections(work / folder, s["passes"][i], secs, line, rep)
        per.append(p)
        along.append(a)
    both = [i for i in per[0] if i in per[1] and per[0][i]["iri"] and per[1][i]["iri"]]
    keys = ("iri", "raw", "band", "proxy", "h1", "h2", "v", "len")
    unflagged = [i for i in both if not (per[0][i]["flag"] or per[1][i]["flag"])]
    alike = [i for i in unflagged if abs(per[0][i]["v"] / per[1][i]["v"] - 1) <= SAME_SPEED]
    return {
        "unflagged": {
            k: differ(per[0], per[1], k, unflagged) + (len(unflagged),) for k in keys[:4]
        },
        "alike": {k: differ(per[0], per[1], k, alike) + (len(alike),) for k in keys[:4]},
        "gravity": [gravity_of(work / f) for f in ("first", "second")],
        "passes": s["passes"],
        "mad_pct": s["mad_pct"],
        "per": per,
        "both": both,
        "differ": {k: differ(per[0], per[1], k, both) for k in keys},
        "along": shifted_r(*along),
    }


def gravity_of(folder: Path) -> np.ndarray:
    """The mean acceleration (m/s^2, phone axes) of an export: where gravity lies in the
    phone, i.e. how it sits in its holder."""
    acc = rd.table(rd.export_lines(folder)[rd.ACC], ["t", "x", "y", "z"])
    return acc[["x", "y", "z"]].mean().to_numpy()


def cut_case(run: Path, window, work: Path) -> Path:
    """The run's export, or the lines with time in ``window`` as a folder."""
    if window is None:
        return run
    return rd.cut_export(rd.export_lines(run), work / "cut", *window)


COLS = (
    ("cover", "{:.2f}"),
    ("v", "{:.1f}"),
    ("v_sd", "{:.2f}"),
    ("heading", "{:.0f}"),
    ("offset", "{:+.1f}"),
    ("acc", "{:.1f}"),
    ("len", "{:.0f}"),
    ("raw", "{:.3f}"),
    ("band", "{:.3f}"),
    ("proxy", "{:.2f}"),
    ("h1", "{:.3f}"),
    ("h2", "{:.3f}"),
    ("iri", "{:.2f}"),
)


def print_case(name: str, c: dict) -> None:
    (a0, a1), (b0, b1) = c["passes"]
    print(
        f"{name}: passes {a0:.0f}-{a1:.0f} s and {b0:.0f}-{b1:.0f} s; roadest compare {c['mad_pct']:.1f} %"
    )
    print(
        "  sec pass "
        + " ".join(f"{k:>7}" for k, _ in COLS)
        + "  roadest-match(start,end - mine, m)"
    )
    for sid in sorted(set(c["per"][0]) | set(c["per"][1])):
        for i in (0, 1):
            r = c["per"][i].get(sid)
            if r is None:
                continue
            cells = " ".join(
                f"{(fmt.format(r[k]) if r[k] is not None else '-'):>7}" for k, fmt in COLS
            )
            m = r["roadest"]
            mt = (
                "none" if m is None else f"{m[0] - r['d'][0]:+.0f},{m[1] - r['d'][1]:+.0f} ({m[2]})"
            )
            print(f"  {sid}  {i}   {cells}  {mt}" + (f"  [{r['flag']}]" if r["flag"] else ""))
    print(f"  over the {len(c['both'])} sections with an IRI in both: mean |diff| % / r")
    for k, (mad, r) in c["differ"].items():
        print(f"    {k:>6}: {mad:5.1f} % / r {r:+.2f}")
    for what in ("unflagged", "alike"):
        print(
            f"  {what}: "
            + "; ".join(f"{k} {m:.1f} % / r {r:+.2f} (n {n})" for k, (m, r, n) in c[what].items())
        )
    print(
        "  mean acceleration (phone axes) per pass: "
        + "; ".join("(" + ", ".join(f"{v:.3f}" for v in g) + ")" for g in c["gravity"])
    )
    print(
        "  along the street (10 m bins of band rms), r at shift m: "
        + ", ".join(f"{k:+.0f}:{v:+.2f}" for k, v in c["along"].items())
    )


def main(argv: list[str] | None = None) -> int:
    runs = rd.runs_from_args(argv, __doc__.splitlines()[0])
    with tempfile.TemporaryDirectory() as tmp:
        for name, (run, window) in CASES.items():
            work = Path(tmp) / name.replace(" ", "_")
            work.mkdir()
            print_case(name, repeat_case(cut_case(runs[run], window, work), work))
    f = proxy_floor(np.random.default_rng(20260))
    print(
        "simulated class B roads, PAPER_CAR, 13 and 12 m/s, mean |diff| per 100 m: the same "
        f"profile driven back: proxy {f['same']['proxy']:.1f} %, IRI {f['same']['iri']:.1f} %; "
        f"an independent profile: proxy {f['other']['proxy']:.1f} %, IRI {f['other']['iri']:.1f} %"
    )
    return 0


def proxy_floor(rng: np.random.Generator, speeds=(13.0, 12.0), n_roads: int = 6) -> dict:
    """What the proxy and the IRI differ by per 100 m on simulated ISO 8608 class B roads
    (``roadest.iso8608.profile``, ``PAPER_CAR`` by ``roadest.vehicle.simulate`` at 200 Hz):
    ``same`` the same profile driven back the other way at the second speed (what two
    passes over the same wheel path would show); ``other`` an independent profile of the
    same class at the second speed (another lane of the same statistics). Mean |diff| in %
    of the mean, as :func:`differ`; the IRI is the profile's own (ASTM E1926)."""
    from roadest import iri, iso8608

    dx, dt, length = 0.05, 0.005, 1300.0
    out = {"same": {"proxy": [], "iri": []}, "other": {"proxy": [], "iri": []}}
    for _ in range(n_roads):
        a, b = iso8608.profile("B", length, dx, rng, n_profiles=2)
        for kind, road2 in (("same", a[::-1]), ("other", b)):
            prox = []
            for road, v in ((a, speeds[0]), (road2, speeds[1])):
                z = vehicle.road_to_time(road, dx, v, dt)
                acc = vehicle.simulate(vehicle.PAPER_CAR, z, dt).a1
                band = bandpass(acc, dt, band_hz(v))
                x = v * dt * np.arange(acc.size)
                k = (x // 100.0).astype(int)
                prox.append(
                    np.array([np.sqrt(np.mean(band[k == j] ** 2)) for j in range(1, 12)])
                    / np.sqrt(iso_power(v, dt))
                )
            seg = iri.iri_segments(np.stack([a, road2]), dx, 100.0, partial=False)[1][:, 1:12]
            if kind == "same":
                seg[1] = seg[1][::-1]
                prox[1] = prox[1][::-1]
            for key, (p, q) in (("proxy", prox), ("iri", seg)):
                out[kind][key].append(100 * np.abs(p - q) / ((p + q) / 2))
    return {k: {q: float(np.mean(v)) for q, v in d.items()} for k, d in out.items()}


if __name__ == "__main__":
    sys.exit(main())
