"""Benchmark of the survey on a simulated network with known truth (docs/survey.md, "Benchmark").

Roads are gently curving lines (a sine of 30 m over 1.5 km) in a local projection near Gyor,
cut into 100 m sections; each direction of travel has its own random ISO 8608 road (class B
or C per road: another wheel path). A drive runs 2 to 5 km of one road in one direction in
its lane (1.75 m right of the centre line) in one of four cars (the paper's quarter-car and
three others), with its speed varying: a cruise speed of 11 to 20 m/s that wanders by 6 %,
and slow-downs (to 4 m/s up to 60 % of the cruise, braking at 1.8 m/s^2, accelerating at
1.2 m/s^2) every 0.6 to 1.5 km. It is written as phyphox writes it (a zip of
Accelerometer.csv, three axes at 100 Hz with gravity and noise at 20 dB on the vertical, and
Location.csv, 1 Hz fixes off the accelerometer's clock with a GPS error that wanders, AR(1)
of 2 m and 30 s plus 1 m white, per axis, and a Doppler speed with 0.15 m/s of noise).

Each car is calibrated by ``roadest calibrate`` (an IRI gain) on three drives over a reference
road of its own with a known IRI per section; every drive is then surveyed twice, with its
car's calibration file (**calibrated**) and without (**uncalibrated**, the nominal car). The
survey's stages run in a pool of ``--jobs`` processes (the library's cost, without
Snakemake's start-up per job). Reported: wall time, CPU seconds per stage, km of drive per CPU
second, peak memory, the aggregation's cost at 1/8, 1/4, 1/2 and all of the drives, and per
section and direction the IRI error against the truth (ORACLE: it reads the true road) and
the interval's coverage, for both surveys.

    .venv/bin/python benchmarks/survey.py            # the small run (6 km, 24 drives)
    .venv/bin/python benchmarks/survey.py --full     # 50 km, 200 drives of 2 to 5 km, 4 cars
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import io
import json
import multiprocessing
import resource
import tempfile
import time
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import signal, stats

from roadest import geo, iri, iso8608, noise, vehicle
from roadest.survey import aggregate, estimate, stages

LAT0, LON0 = 47.69, 17.63
DX = 0.05
DT = 1e-3
RATE_DECIMATE = 10  # 1 kHz simulation, 100 Hz recording
SECTION_M = 100.0
LANE_M = 1.75
LEAD_M = 40.0  # recorded before the drive's first metre and after its last
PAD_M = 100.0  # the profiles run this far beyond each road's ends
ROAD_GAP_M = 400.0
TOLERANCE_M = 15.0
CAL_ROAD_M = 1200.0
CAL_SPEEDS = (12.0, 16.0, 20.0)
P = vehicle.PAPER_CAR
CARS = {
    "a": P,
    "b": dataclasses.replace(P, m1=1.3 * P.m1, k1=1.3 * P.k1),
    "c": dataclasses.replace(P, m1=0.8 * P.m1, c1=1.4 * P.c1),
    "d": dataclasses.replace(P, k1=0.75 * P.k1, k2=1.2 * P.k2, c1=0.8 * P.c1),
}
SIZES = {
    "tiny": {"roads": 1, "road_m": 1500.0, "drives": 8, "km": (0.8, 1.2)},
    "small": {"roads": 2, "road_m": 3000.0, "drives": 24, "km": (1.5, 2.5)},
    "full": {"roads": 10, "road_m": 5000.0, "drives": 200, "km": (2.0, 5.0)},
}

# ----------------------------------------------------------------------------- the world


def centreline(k: int, road_m: float) -> np.ndarray:
    """Road ``k``'s centre line, points (x, y) 1 m apart in x, m in the local projection, from
    ``PAD_M`` before its start to ``PAD_M`` beyond ``road_m`` of arc length (the lanes run on
    beyond the sections); column 2 is the arc length from the start."""
    x = np.arange(-2 * PAD_M, 1.2 * road_m + 2 * PAD_M, 1.0)
    y = ROAD_GAP_M * k + 30.0 * np.sin(2 * np.pi * x / 1500.0 + k)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    s -= np.interp(0.0, x, s)
    keep = (s >= -PAD_M - 2) & (s <= road_m + PAD_M + 2)
    return np.column_stack([x[keep], y[keep], s[keep]])


def along(line: np.ndarray, s: np.ndarray, offset: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Points at arc length ``s`` of ``line``, ``offset`` m to the left of its direction."""
    x, y = np.interp(s, line[:, 2], line[:, 0]), np.interp(s, line[:, 2], line[:, 1])
    h = 0.5
    dx = np.interp(s + h, line[:, 2], line[:, 0]) - np.interp(s - h, line[:, 2], line[:, 0])
    dy = np.interp(s + h, line[:, 2], line[:, 1]) - np.interp(s - h, line[:, 2], line[:, 1])
    n = np.hypot(dx, dy)
    return x - offset * dy / n, y + offset * dx / n


def network(n_roads: int, road_m: float, crs):
    """The sections: GeoDataFrame (``id``, LineStrings in WGS84) and each road's centre line."""
    import geopandas as gpd
    import shapely

    rows, geoms, lines = [], [], []
    for k in range(n_roads):
        line = centreline(k, road_m)
        lines.append(line)
        for j in range(int(road_m // SECTION_M)):
            s = np.linspace(j * SECTION_M, (j + 1) * SECTION_M, 21)
            x, y = along(line, s, np.zeros_like(s))
            lat, lon = geo.to_wgs84(x, y, crs)
            rows.append({"id": f"r{k}-{j:02d}", "road": k})
            geoms.append(shapely.LineString(np.c_[lon, lat]))
    return gpd.GeoDataFrame(rows, geometry=geoms, crs=geo.WGS84), lines


def speed_profile(length_m: float, rng, slow_downs: bool = True, v0: float | None = None):
    """Travel ``u(t)`` (m) at 20 Hz over ``length_m``: a wandering cruise speed with slow-downs
    and rate-limited accelerations; returns (t, u, v)."""
    v0 = float(rng.uniform(11.0, 20.0)) if v0 is None else v0
    zones, u = [], float(rng.uniform(200.0, 900.0))
    while slow_downs and u < length_m - 100.0:
        zones.append((u, u + rng.uniform(60.0, 200.0), rng.uniform(4.0, 0.6 * v0)))
        u += float(rng.uniform(600.0, 1500.0))
    wave, phase = float(rng.uniform(400.0, 900.0)), float(rng.uniform(0, 2 * np.pi))
    h, t, u, v = 0.05, [0.0], [0.0], [v0]
    while u[-1] < length_m:
        target = v0 * (1 + 0.06 * np.sin(2 * np.pi * u[-1] / wave + phase))
        for a, b, vmin in zones:
            # brake early enough to reach vmin at the zone's start
            if a - (v[-1] ** 2 - vmin**2) / (2 * 1.8) <= u[-1] <= b:
                target = min(target, vmin)
        dv = float(np.clip(target - v[-1], -1.8 * h, 1.2 * h))
        v.append(v[-1] + dv)
        u.append(u[-1] + h * (v[-2] + v[-1]) / 2)
        t.append(t[-1] + h)
    return np.array(t), np.array(u), np.array(v)


def phyphox_zip(path: Path, name: str, t, a1, along_acc, fixes: pd.DataFrame, rng) -> None:
    """Write a phyphox export: Accelerometer.csv (phone flat, z up) and Location.csv."""
    n = t.size
    sd = 0.02
    acc = pd.DataFrame({
        "Time (s)": t,
        "X (m/s^2)": rng.normal(0, sd, n),
        "Y (m/s^2)": along_acc + rng.normal(0, sd, n),
        "Z (m/s^2)": a1 + 9.81,
    })  # fmt: skip
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        for member, frame in (("Accelerometer.csv", acc), ("Location.csv", fixes)):
            buf = io.StringIO()
            frame.to_csv(buf, index=False, float_format="%.9E")
            z.writestr(f"{name}/{member}", buf.getvalue())


def record(path: Path, name: str, car, profile, u0: float, u_at, xy_at, length_m, rng, **kw):
    """Simulate one drive of ``length_m`` from travel ``u0`` and write it (:func:`phyphox_zip`).

    ``profile`` is the road along the travel on ``u = u_at + i DX``; ``xy_at(u)`` gives the
    lane's position (x, y) at travel ``u``. Returns the drive's length recorded, m."""
    th, uh, vh = speed_profile(length_m + 2 * LEAD_M, rng, **kw)
    t_sim = np.arange(0.0, th[-1], DT)
    u = u0 - LEAD_M + np.interp(t_sim, th, uh)
    z = np.interp(u, u_at + DX * np.arange(profile.size), profile)
    a1 = vehicle.simulate(car, z, DT).sensors()["a1"]
    a1 = signal.decimate(a1, RATE_DECIMATE, ftype="fir", zero_phase=True)
    a1 = noise.add_noise(a1, 20.0, rng)
    t = np.arange(a1.size) * DT * RATE_DECIMATE
    along_acc = np.interp(t, th[1:], np.diff(vh) / np.diff(th))
    # 1 Hz fixes, off the accelerometer's clock; GPS error AR(1) (2 m, 30 s) + 1 m white
    tf = np.arange(rng.uniform(0.2, 0.9), t[-1] - 0.1, 1.0)
    tf = tf + rng.normal(0, 0.01, tf.size)
    phi = np.exp(-1.0 / 30.0)
    err = np.zeros((tf.size, 2))
    err[0] = rng.normal(0, 2.0, 2)
    for i in range(1, tf.size):
        err[i] = phi * err[i - 1] + rng.normal(0, 2.0 * np.sqrt(1 - phi**2), 2)
    err += rng.normal(0, 1.0, err.shape)
    uf = u0 - LEAD_M + np.interp(tf, th, uh)
    x, y = xy_at(uf)
    lat, lon = geo.to_wgs84(x + err[:, 0], y + err[:, 1], CRS)
    vf = np.interp(tf, th, vh) + rng.normal(0, 0.15, tf.size)
    fixes = pd.DataFrame({
        "Time (s)": tf, "Latitude (°)": lat, "Longitude (°)": lon,
        "Height (m)": 120.0 + rng.normal(0, 2, tf.size), "Velocity (m/s)": np.maximum(vf, 0),
        "Direction (°)": np.zeros(tf.size), "Horizontal Accuracy (m)": rng.uniform(3, 6, tf.size),
        "Vertical Accuracy (°)": rng.uniform(3, 6, tf.size),
    })  # fmt: skip
    phyphox_zip(path, name, t, a1, along_acc, fixes, rng)
    return float(uh[-1])


# ----------------------------------------------------------------------------- the survey

CRS = geo.local_crs([LAT0], [LON0])
WORLD: dict = {}  # set before the pool forks: lines, profiles, road_m, work, net, calibrations


def lane(k: int, d: int):
    """``xy_at(u)`` for road ``k`` in direction ``d`` (travel ``u`` from the road's start
    in that direction)."""
    line, road_m = WORLD["lines"][k], WORLD["road_m"]

    def xy_at(u):
        s = u if d == 1 else road_m - u
        return along(line, s, np.full_like(s, -LANE_M * d))

    return xy_at


def pass_speeds(profile_path: str, matches: pd.DataFrame) -> list[dict]:
    """Per matched run: the lowest and highest speed within it (from the profile's time), m/s."""
    frame, _ = estimate.read(profile_path, stages.PROFILE)
    x, t = frame["distance_m"].to_numpy(), frame["time_s"].to_numpy()
    out = []
    for r in matches.itertuples():
        grid = np.arange(r.start_m, r.end_m + 1e-9, 5.0)
        v = np.diff(grid) / np.maximum(np.diff(np.interp(grid, x, t)), 1e-9)
        out.append({"id": r.id, "direction": int(r.direction), "start_m": float(r.start_m),
                    "v_min": float(v.min()) if v.size else np.nan,
                    "v_max": float(v.max()) if v.size else np.nan})  # fmt: skip
    return out


def run_drive(spec: dict) -> dict:
    """Simulate one drive and run its stages twice (with and without its car's calibration)."""
    w, did, k, d = WORLD["work"], spec["id"], spec["road"], spec["direction"]
    rng = np.random.default_rng(spec["seed"])
    cpu = {}
    c = time.process_time()
    path = w / f"{did}.zip"
    recorded = record(path, did, CARS[spec["car"]], WORLD["profiles"][(k, d)], spec["u0"],
                      -PAD_M, lane(k, d), spec["length_m"], rng)  # fmt: skip
    cpu["simulate"] = time.process_time() - c
    out = {"id": did, "car": spec["car"], "km": (recorded) / 1000.0, "matches": {}}
    for mode, cal in (("calibrated", WORLD["calibrations"][spec["car"]]), ("uncalibrated", None)):
        p, s, m = (str(w / f"{did}.{mode}.{x}.parquet") for x in ("p", "s", "m"))
        for stage, call, call_args in (
            ("profile", stages.profile, (str(path), cal, p, did, spec["car"])),
            ("segments", stages.segments, (p, s, 100.0)),
            ("matches", stages.matches, (p, WORLD["net"], m, TOLERANCE_M)),
        ):
            c = time.process_time()
            call(*call_args)
            cpu[stage] = cpu.get(stage, 0.0) + time.process_time() - c
        out["matches"][mode] = m
        if mode == "calibrated":
            out["speeds"] = pass_speeds(p, estimate.read(m, stages.MATCHES)[0])
        Path(p).unlink()
    path.unlink()
    out["cpu"] = cpu
    return out


def calibrate_car(name: str, car, rng) -> str:
    """``roadest calibrate`` (an IRI gain) for ``car`` on drives over its own reference road."""
    from roadest.cli import main as cli

    w = WORLD["work"]
    road = iso8608.profile("B", CAL_ROAD_M + 2 * PAD_M, DX, rng)
    n_sec = int((CAL_ROAD_M - 2 * LEAD_M) // SECTION_M)
    # the recording starts LEAD_M before travel 0; sections along the drive's distance
    ref = []
    for j in range(n_sec):
        a = LEAD_M + j * SECTION_M
        i0 = int(round((a + PAD_M) / DX))  # distance = travel
        ref.append({"start_m": a, "end_m": a + SECTION_M,
                    "iri_m_per_km": iri.iri(road[i0 : i0 + int(SECTION_M / DX) + 1], DX)})  # fmt: skip
    pd.DataFrame(ref).to_csv(w / f"ref-{name}.csv", index=False)
    x = np.arange(-PAD_M - 10.0, CAL_ROAD_M + PAD_M + 10.0)
    line = np.column_stack([x, np.full(x.size, -5000.0), x])
    drives = []
    for v in CAL_SPEEDS:
        p = w / f"cal-{name}-{v:g}.zip"
        record(p, p.stem, car, road, LEAD_M, -PAD_M,
               lambda u: along(line, u, np.full_like(u, -LANE_M)),
               CAL_ROAD_M - 2 * LEAD_M, rng, slow_downs=False, v0=v)  # fmt: skip
        drives.append(str(p))
    out = str(w / f"cal-{name}.yaml")
    assert cli(["calibrate", *drives, "--reference-iri", str(w / f"ref-{name}.csv"), "--iri-model", "gain",
                "--out", out, "--json"]) == 0  # fmt: skip
    return out


def truth_table(n_roads: int, road_m: float) -> dict:
    """ORACLE: the true IRI of each section and direction, from the simulated roads."""
    out = {}
    n = int(SECTION_M / DX)
    for k in range(n_roads):
        for d in (1, -1):
            p = WORLD["profiles"][(k, d)]
            for j in range(int(road_m // SECTION_M)):
                a = j * SECTION_M if d == 1 else road_m - (j + 1) * SECTION_M  # along the travel
                i0 = int(round((a + PAD_M) / DX))
                out[(f"r{k}-{j:02d}", d)] = iri.iri(p[i0 : i0 + n + 1], DX)
    return out


def scored(table: pd.DataFrame, truth: dict) -> pd.DataFrame:
    t = table[table["passes"] > 0].copy()
    t["truth"] = [truth[(i, d)] for i, d in zip(t["id"], t["direction"])]
    t["err_pct"] = 100.0 * (t["iri_m_per_km"] - t["truth"]) / t["truth"]
    t["covered"] = (t["ci_low"] <= t["truth"]) & (t["truth"] <= t["ci_high"])
    return t


def interval_check(passes: pd.DataFrame, truth: dict) -> dict:
    """The per-pass errors against the truth (ORACLE) and the coverage of other intervals on
    the same passes: the passes' own t-interval (two passes or more) and the interval with the
    per-pass model's sd replaced by the pooled scatter between passes over the survey."""
    p = passes.copy()
    p["truth"] = [truth[(i, d)] for i, d in zip(p["id"], p["direction"])]
    p["rel"] = p["iri_m_per_km"] / p["truth"] - 1
    g = p.groupby(["id", "direction"])
    rec = g.agg(n=("rel", "size"), m=("iri_m_per_km", "mean"), sd=("iri_m_per_km", "std"),
                truth=("truth", "first"))  # fmt: skip
    multi = rec[rec["n"] >= 2]
    pooled_rel_sd = float(np.sqrt(np.sum((multi["n"] - 1) * (multi["sd"] / multi["m"]) ** 2)
                                  / np.sum(multi["n"] - 1)))  # fmt: skip
    pooled_df = float(np.sum(multi["n"] - 1))
    tq = stats.t.ppf(0.975, multi["n"] - 1)
    half = tq * multi["sd"] / np.sqrt(multi["n"])
    own = float(
        ((multi["m"] - half <= multi["truth"]) & (multi["truth"] <= multi["m"] + half)).mean()
    )
    half = stats.t.ppf(0.975, pooled_df) * pooled_rel_sd * rec["m"] / np.sqrt(rec["n"])
    pooled = float(((rec["m"] - half <= rec["truth"]) & (rec["truth"] <= rec["m"] + half)).mean())
    fixed = [
        lo <= t <= hi
        for (v, t) in zip(g["iri_m_per_km"].apply(np.asarray), rec["truth"])
        for _, lo, hi in [aggregate.interval(v, rel_sd=aggregate.PASS_REL_SD)]
    ]
    err = g.agg(m=("rel", "mean"), v=("rel", "var"), n=("rel", "size")).dropna()
    per_car = p.groupby("car")["rel"].agg(["mean", "std"]) * 100
    return {
        "pass_error_mean_pct": round(100 * float(p["rel"].mean()), 2),
        "pass_error_sd_pct": round(100 * float(p["rel"].std()), 2),
        "pass_error_by_car_pct": {c: [round(r["mean"], 2), round(r["std"], 2)] for c, r in per_car.iterrows()},
        "between_pass_rel_sd_pct": round(100 * pooled_rel_sd, 2),
        "records_with_2_passes_or_more": int(len(multi)),
        "coverage_passes_own_t_interval": round(own, 4),
        "coverage_pooled_scatter_interval": round(pooled, 4),
        "coverage_fixed_8pct_model": round(float(np.mean(fixed)), 4),
        "record_mean_error_sd_pct": round(100 * float(err["m"].std()), 2),
        "record_sd_from_pass_scatter_pct": round(100 * float(np.sqrt((err["v"] / err["n"]).mean())), 2),
    }  # fmt: skip


def all_passes(match_paths: dict, lengths: dict) -> pd.DataFrame:
    """Every pass the aggregation uses (:func:`aggregate.passes_of`), with drive and car."""
    out = []
    for did, path in match_paths.items():
        m, meta = estimate.read(path, stages.MATCHES)
        if m.empty:
            continue
        p = aggregate.passes_of(m, lengths)
        p = p[(p["coverage"] >= aggregate.MIN_PASS_COVERAGE) & p["iri_m_per_km"].notna()]
        out.append(p.assign(drive=did, car=meta["car"]))
    return pd.concat(out, ignore_index=True)


def summary(t: pd.DataFrame) -> dict:
    return {
        "records": int(len(t)),
        "passes_per_record_median": float(t["passes"].median()),
        "mean_error_pct": round(float(t["err_pct"].mean()), 2),
        "per_direction_mean_error_pct": {
            int(d): round(float(t.loc[t["direction"] == d, "err_pct"].mean()), 2) for d in (1, -1)
        },
        "mean_abs_error_pct": round(float(t["err_pct"].abs().mean()), 2),
        "records_within_5pct": round(float((t["err_pct"].abs() <= 5).mean()), 4),
        "interval_coverage": round(float(t["covered"].mean()), 4),
        "per_direction_coverage": {
            int(d): round(float(t.loc[t["direction"] == d, "covered"].mean()), 4) for d in (1, -1)
        },
    }


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--full", action="store_true", help="50 km, 200 drives of 2 to 5 km")
    ap.add_argument("--size", choices=sorted(SIZES), help="tiny (the tests'), small, full")
    ap.add_argument("--jobs", type=int, default=2, help="processes running the drives")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", help="also write the result as JSON here")
    ap.add_argument("--work", help="keep the artifacts in this folder (default: a temporary one)")
    ap.add_argument(
        "--reuse",
        action="store_true",
        help="aggregate the drives of an earlier run in --work again (no simulation)",
    )
    args = ap.parse_args(argv)
    name = args.size or ("full" if args.full else "small")
    size = SIZES[name]
    rng = np.random.default_rng(args.seed)
    wall0 = time.perf_counter()
    road_m, n_roads = size["road_m"], size["roads"]
    net, lines = network(n_roads, road_m, CRS)
    profiles = {}
    for k in range(n_roads):
        cls = "B" if k % 2 == 0 else "C"
        for d in (1, -1):
            profiles[(k, d)] = iso8608.profile(cls, road_m + 2 * PAD_M, DX, rng)
    specs = []
    for i in range(size["drives"]):
        length = float(rng.uniform(*size["km"])) * 1000.0
        specs.append({
            "id": f"d{i:03d}", "road": int(rng.integers(n_roads)),
            "direction": int(rng.choice([1, -1])), "car": "abcd"[i % 4],
            "u0": float(rng.uniform(0.0, road_m - length)), "length_m": length,
            "seed": int(rng.integers(2**31)),
        })  # fmt: skip
    if args.reuse and not args.work:
        ap.error("--reuse needs --work")
    with contextlib.ExitStack() as stack:
        w = Path(args.work or stack.enter_context(tempfile.TemporaryDirectory()))
        w.mkdir(parents=True, exist_ok=True)
        geo.write_network(net, w / "net.gpkg")
        WORLD.update(lines=lines, profiles=profiles, road_m=road_m, work=w, net=str(w / "net.gpkg"))
        if args.reuse:
            done, cpu_cal, wall_drives = json.loads((w / "drives.json").read_text())
        else:
            c = time.process_time()
            WORLD["calibrations"] = {n: calibrate_car(n, car, rng) for n, car in CARS.items()}
            cpu_cal = time.process_time() - c
            wall_drives0 = time.perf_counter()
            if args.jobs == 1:
                done = [run_drive(spec) for spec in specs]
            else:
                with multiprocessing.get_context("fork").Pool(args.jobs) as pool:
                    done = pool.map(run_drive, specs, chunksize=1)
            wall_drives = time.perf_counter() - wall_drives0
            (w / "drives.json").write_text(json.dumps([done, cpu_cal, wall_drives]))
        gains = {n: estimate.read_calibration(str(w / f"cal-{n}.yaml")).gain for n in CARS}
        cpu = {k: sum(r["cpu"][k] for r in done) for k in done[0]["cpu"]}
        km = sum(r["km"] for r in done)
        truth = truth_table(n_roads, road_m)
        lengths = {
            sid: float(np.sum(geo.wgs84_distance(*aggregate._ends(g))))
            for sid, g in zip(net["id"], net.geometry)
        }
        results, scaling = {}, []
        for mode in ("calibrated", "uncalibrated"):
            paths = [r["matches"][mode] for r in done]
            if mode == "calibrated":
                # the last point (all the drives) is the survey's own aggregation
                for n in sorted({max(1, len(done) // f) for f in (8, 4, 2, 1)}):
                    c = time.process_time()
                    found = {
                        r["id"]: estimate.read(r["matches"][mode], stages.MATCHES)[0]
                        for r in done[:n]
                    }
                    c_read = time.process_time() - c
                    drives = {d: {"car": "x", "calibrated": True} for d in found}
                    aggregate.network_table(net, found, drives)
                    c_table = time.process_time() - c - c_read
                    stem = f"sections-{mode}" if n == len(done) else f"scale-{n}"
                    stages.network_table(WORLD["net"], paths[:n], str(w / stem))
                    c_all = time.process_time() - c - c_read - c_table
                    scaling.append({"drives": n, "read_s": round(c_read, 3), "table_s": round(c_table, 3),
                                    "stage_s": round(c_all, 3)})  # fmt: skip
                cpu[f"aggregate_{mode}"] = c_all
            else:
                c = time.process_time()
                stages.network_table(WORLD["net"], paths, str(w / f"sections-{mode}"))
                cpu[f"aggregate_{mode}"] = time.process_time() - c
            t = scored(pd.read_csv(w / f"sections-{mode}.csv"), truth)
            results[mode] = summary(t)
            passes = all_passes({r["id"]: r["matches"][mode] for r in done}, lengths)
            results[mode]["interval_check"] = interval_check(passes, truth)
        # passes by how much the speed varies within them (calibrated survey, ORACLE truth)
        sp = pd.DataFrame([s | {"drive": r["id"]} for r in done for s in r["speeds"]])
        cal_passes = all_passes({r["id"]: r["matches"]["calibrated"] for r in done}, lengths)
        sp = cal_passes.merge(sp, on=["drive", "id", "direction", "start_m"], how="left")
        sp["truth"] = [truth[(i, d)] for i, d in zip(sp["id"], sp["direction"])]
        sp["err"] = 100 * (sp["iri_m_per_km"] / sp["truth"] - 1)
        ratio = sp["v_min"] / sp["v_max"]
        by_speed = {
            name: {"passes": int(sel.sum()), "mean_error_pct": round(float(sp.loc[sel, "err"].mean()), 2),
                   "sd_pct": round(float(sp.loc[sel, "err"].std()), 2)}
            for name, sel in (("steady (v_min/v_max >= 0.9)", ratio >= 0.9),
                              ("varying (0.6 to 0.9)", (ratio >= 0.6) & (ratio < 0.9)),
                              ("slowing down (under 0.6)", ratio < 0.6))
        }  # fmt: skip
    wall = time.perf_counter() - wall0
    peak_self = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    peak_child = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
    # one survey: half the per-drive stages (each drive ran them twice) and one aggregation
    one = sum(cpu[k] for k in ("profile", "segments", "matches")) / 2 + cpu["aggregate_calibrated"]
    out = {
        "size": name, "reused": bool(args.reuse), "roads": n_roads, "road_m": road_m,
        "network_km": round(len(net) * SECTION_M / 1000, 1), "sections": int(len(net)),
        "drives": len(done), "drive_km": round(km, 1), "jobs": args.jobs,
        "wall_s": round(wall, 1), "wall_drives_s": round(wall_drives, 1),
        "cpu_s": {k: round(v, 1) for k, v in cpu.items()} | {"calibrate": round(cpu_cal, 1)},
        "survey_cpu_s": round(one, 1), "km_per_cpu_s": round(km / one, 2),
        "peak_rss_mb": {"main": round(peak_self, 1), "largest_worker": round(peak_child, 1)},
        "calibration_gains": {k: round(v, 4) for k, v in gains.items()},
        "aggregate_scaling_cpu_s": scaling, "passes_by_speed_variation": by_speed,
        "results": results,
    }  # fmt: skip
    text = json.dumps(out, indent=1)
    print(text)
    if args.out:
        Path(args.out).write_text(text + "\n", encoding="utf-8")
    return out


if __name__ == "__main__":
    main()
