"""Benchmark of the survey on a simulated network with known truth (docs/survey.md, "Benchmark").

Roads are straight lines in a local projection near Gyor, cut into 100 m sections; each
direction of travel has its own random ISO 8608 road (another wheel path). Each drive runs
one road in one direction at a constant speed (12 to 22 m/s) in the paper's quarter-car
(``calibrated``: the nominal car the estimator assumes) or in a car 30 % heavier and 30 %
stiffer (``uncalibrated``), recorded as a phone logs it: ``a1`` at 100 Hz with noise at
20 dB, GPS at 1 Hz with 3 m of noise, written as a plain CSV. The survey's stages run in
this process (the library's cost, without Snakemake's start-up per job). Reported: CPU
seconds per stage, km of drive per CPU second, peak memory, the per-section IRI error
against the truth (ORACLE: it reads the true road) and the interval's coverage, for each car.

    .venv/bin/python benchmarks/survey.py [--roads 2] [--road-m 1000] [--passes 3] [--seed 1]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import resource
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import signal

from roadest import geo, iri, iso8608, noise, vehicle
from roadest.survey import stages

LAT0, LON0 = 47.69, 17.63
DX = 0.05
DT = 1e-3
RATE_DECIMATE = 10  # 1 kHz simulation, 100 Hz recording
SECTION_M = 100.0
CARS = {
    "calibrated": vehicle.PAPER_CAR,
    "uncalibrated": dataclasses.replace(
        vehicle.PAPER_CAR, m1=1.3 * vehicle.PAPER_CAR.m1, k1=1.3 * vehicle.PAPER_CAR.k1
    ),
}


def network(n_roads: int, road_m: float):
    """Roads ``k`` from (0, 300 k) east for ``road_m``; sections of 100 m; GeoDataFrame."""
    import geopandas as gpd
    import shapely

    crs = geo.local_crs([LAT0], [LON0])
    rows, geoms = [], []
    for k in range(n_roads):
        for j in range(int(road_m // SECTION_M)):
            x = np.array([j * SECTION_M, (j + 1) * SECTION_M])
            lat, lon = geo.to_wgs84(x, np.full(2, 300.0 * k), crs)
            rows.append({"id": f"r{k}-{j:02d}", "road": k, "start": j * SECTION_M})
            geoms.append(shapely.LineString(np.c_[lon, lat]))
    return gpd.GeoDataFrame(rows, geometry=geoms, crs=geo.WGS84), crs


def drive_csv(path, road, direction, road_m, profile, car, speed, crs, rng) -> None:
    """One drive over road ``road`` in ``direction``, 40 m run-in and run-out beyond its ends."""
    lead = 40.0
    t_sim = vehicle.road_to_time(profile, DX, speed, DT)
    a1 = vehicle.simulate(car, t_sim, DT).sensors()["a1"]
    a1 = signal.decimate(a1, RATE_DECIMATE, ftype="fir", zero_phase=True)
    a1 = noise.add_noise(a1, 20.0, rng) + 9.81
    t = np.arange(a1.size) * DT * RATE_DECIMATE
    s = speed * t - lead  # travelled along the road from its start (direction +1) or end
    x = s if direction == 1 else road_m - s
    fix_t = np.floor(t)  # 1 Hz fixes, held between updates
    fx = (speed * fix_t - lead) if direction == 1 else road_m - (speed * fix_t - lead)
    gps = rng.normal(0, 3.0, (int(fix_t[-1]) + 1, 2))
    e = fx + gps[fix_t.astype(int), 0]
    n = 300.0 * road + gps[fix_t.astype(int), 1]
    lat, lon = geo.to_wgs84(e, n, crs)
    del x
    pd.DataFrame({"time": t, "a1": a1, "lat": lat, "lon": lon}).to_csv(path, index=False)


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--roads", type=int, default=2)
    ap.add_argument("--road-m", type=float, default=1000.0)
    ap.add_argument("--passes", type=int, default=3, help="passes per road, direction and car")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    net, crs = network(args.roads, args.road_m)
    lead = 40.0
    total = args.road_m + 2 * lead
    truth, profiles = {}, {}
    for k in range(args.roads):
        for d in (1, -1):
            p = iso8608.profile("B", total, DX, rng)  # along the travel
            profiles[(k, d)] = p
            for j in range(int(args.road_m // SECTION_M)):
                # section j spans chainage [100 j, 100 (j + 1)]; along the travel that is
                a = j * SECTION_M if d == 1 else args.road_m - (j + 1) * SECTION_M
                i0 = int(round((lead + a) / DX))
                truth[(f"r{k}-{j:02d}", d)] = iri.iri(p[i0 : i0 + int(SECTION_M / DX) + 1], DX)
    cpu = {"simulate": 0.0, "profile": 0.0, "segments": 0.0, "matches": 0.0, "aggregate": 0.0}
    km = 0.0
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        w = Path(tmp)
        geo.write_network(net, w / "net.gpkg")
        for car_name, car in CARS.items():
            matches = []
            for k in range(args.roads):
                for d in (1, -1):
                    for i in range(args.passes):
                        did = f"{car_name}-{k}-{'f' if d == 1 else 'b'}{i}"
                        speed = float(rng.uniform(12.0, 22.0))
                        c0 = time.process_time()
                        drive_csv(
                            w / f"{did}.csv",
                            k,
                            d,
                            args.road_m,
                            profiles[(k, d)],
                            car,
                            speed,
                            crs,
                            rng,
                        )
                        c1 = time.process_time()
                        stages.profile(
                            str(w / f"{did}.csv"), None, str(w / f"{did}.p.parquet"), did, car_name
                        )
                        c2 = time.process_time()
                        stages.segments(
                            str(w / f"{did}.p.parquet"), str(w / f"{did}.s.parquet"), 100.0
                        )
                        c3 = time.process_time()
                        stages.matches(
                            str(w / f"{did}.p.parquet"),
                            str(w / "net.gpkg"),
                            str(w / f"{did}.m.parquet"),
                            15.0,
                        )
                        c4 = time.process_time()
                        cpu["simulate"] += c1 - c0
                        cpu["profile"] += c2 - c1
                        cpu["segments"] += c3 - c2
                        cpu["matches"] += c4 - c3
                        km += total / 1000.0
                        matches.append(str(w / f"{did}.m.parquet"))
            c0 = time.process_time()
            stages.network_table(str(w / "net.gpkg"), matches, str(w / f"sections-{car_name}"))
            cpu["aggregate"] += time.process_time() - c0
            table = pd.read_csv(w / f"sections-{car_name}.csv")
            table["truth"] = [truth[(i, d)] for i, d in zip(table["id"], table["direction"])]
            ok = table["iri_m_per_km"].notna()
            err = 100.0 * (table["iri_m_per_km"] - table["truth"]) / table["truth"]
            cover = (table["ci_low"] <= table["truth"]) & (table["truth"] <= table["ci_high"])
            results[car_name] = {
                "records": int(ok.sum()),
                "of": int(len(table)),
                "mean_error_pct": float(err[ok].mean()),
                "mean_abs_error_pct": float(err[ok].abs().mean()),
                "records_within_5pct": float((err[ok].abs() <= 5).mean()),
                "per_direction_mean_error_pct": {
                    int(d): float(err[ok & (table["direction"] == d)].mean()) for d in (1, -1)
                },
                "interval_coverage": float(cover[ok].mean()),
            }
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    est = cpu["profile"] + cpu["segments"] + cpu["matches"] + cpu["aggregate"]
    out = {
        "roads": args.roads, "road_m": args.road_m, "sections": int(len(net)),
        "drives": 2 * 2 * args.roads * args.passes, "drive_km": round(km, 2),
        "cpu_s": {k: round(v, 2) for k, v in cpu.items()},
        "km_per_cpu_s_survey": round(km / est, 3), "peak_rss_mb": round(peak_mb, 1),
        "results": results,
    }  # fmt: skip
    print(json.dumps(out, indent=1))
    return out


if __name__ == "__main__":
    main()
