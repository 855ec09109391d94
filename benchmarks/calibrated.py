"""CPU per sample of the study's ``calibrated`` estimator, on the first samples of its cells.

``python benchmarks/calibrated.py [--samples N] [--conditions a,b] [--json out.json]``: for each
condition (default the study's cells of ``calibrated``: class C, m1, k1 and c1
+-60 %, 54 km/h, 9.5 dB), the samples as the workflow's artifacts hold them
(:func:`roadest.study.chain.simulate`), their reference drives
(:func:`roadest.study.reference_inputs.references`, counted in the estimator's CPU by the
estimates job) and the estimator, each timed by ``time.process_time``; then the band error
and the IRI error per sample (:func:`roadest.metrics.sample_errors`), so two versions of the
code can be compared sample by sample.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from roadest import config, estimators, metrics
from roadest.study import chain, design, jobs, reference_inputs, settings

CELL = {"road_class": "C", "param": "mkc", "var_pct": 60.0, "speed_kmh": 54.0, "snr_db": 9.5}
"""The realism study's cell (config/config.yaml, ``studies: realism``)."""


def run(cfg, cond: str, n: int) -> dict:
    """CPU per sample (reference drives, estimator) and the per-sample errors of one cell."""
    c = CELL
    samples = np.arange(n)
    cell = design.Cell(c["road_class"], c["param"], c["var_pct"], c["speed_kmh"], c["snr_db"], cond)
    sim = chain.simulate(cfg, cell, samples)
    key = (c["road_class"], cond, c["param"], c["var_pct"], c["speed_kmh"])
    rjob = jobs.ResponsesJob.of(settings.responses_settings(cfg, *key, 0))
    noisy = settings.noisy_settings(cfg, *key, c["snr_db"], 0)
    recorder = dict(jobs.NoisyJob.of(noisy).recorder)
    c0 = time.process_time()
    ref = reference_inputs.references(rjob, recorder, c["snr_db"], samples)
    c1 = time.process_time()
    obs = {"a1": sim.observed["a1"].astype(float)}
    road, _ = estimators.estimate_with_info(
        "calibrated", obs, sim.dt, sim.speed, cfg.nominal_car, reference=ref
    )
    c2 = time.process_time()
    band = tuple(cfg.band_cycles_per_m)
    true = sim.true_road.astype(float)
    scores = metrics.sample_errors(true, road, sim.dt, sim.speed, band, cfg.margin_m, sim.truth)
    return {
        "references_cpu_s_per_sample": (c1 - c0) / n,
        "estimator_cpu_s_per_sample": (c2 - c1) / n,
        "relative_error": np.asarray(scores["relative_error"], float).tolist(),
        "iri_error": np.asarray(scores["iri_error"], float).tolist(),
    }


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--samples", type=int, default=24, help="first samples of each cell (24)")
    p.add_argument(
        "--conditions",
        default="phone_dashboard,phone_floor,paper",
        help="comma-separated (default: the study's calibrated cells, phone_dashboard,phone_floor,paper)",
    )
    p.add_argument("--json", help="write the per-sample results here")
    args = p.parse_args(argv)
    cfg = config.load([])
    out = {}
    for cond in args.conditions.split(","):
        r = out[cond] = run(cfg, cond, args.samples)
        e, ie = np.array(r["relative_error"]), np.abs(np.array(r["iri_error"]))
        se = e.std(ddof=1) / np.sqrt(e.size)
        cpu = r["references_cpu_s_per_sample"] + r["estimator_cpu_s_per_sample"]
        print(
            f"{cond}: {cpu:.3f} CPU s per sample (reference drives "
            f"{r['references_cpu_s_per_sample']:.3f}, estimator {r['estimator_cpu_s_per_sample']:.3f}); "
            f"band error mean {e.mean():.2f} % (se {se:.2f}) max {e.max():.2f} %; "
            f"|IRI error| mean {ie.mean():.2f} %",
            flush=True,
        )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
