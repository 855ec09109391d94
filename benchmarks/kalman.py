"""CPU per sample of ``kalman``'s smoother, modal against the step-by-step recursion.

``python benchmarks/kalman.py [--samples N] [--repeats R]``: on the estimator batch of
benchmarks/README.md section 4 (:func:`roadest_bench.micro.batch`, 9.5 dB), in the jobs'
environment (one BLAS thread), ``kalman_road`` with its modal smoother and with every sample
forced through the step-by-step recursion (``max_cond=0``), each the median CPU of
``repeats`` calls after a first; then the largest difference of the two estimated roads per
sample, over that sample's largest |road|.
"""

from __future__ import annotations

import argparse
import functools
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from roadest_bench.micro import batch  # noqa: E402
from roadest_bench.runner import job_environment  # noqa: E402
from roadest_bench.settings import BATCH_LENGTH, DT, SNR_DB, SPEED  # noqa: E402

MARK = "ROADEST_KALMAN_BENCH"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--samples", type=int, default=500, help="batch size (500)")
    parser.add_argument("--repeats", type=int, default=2, help="timed calls per route (2)")
    args = parser.parse_args(argv)
    if os.environ.get(MARK) != "1":  # the jobs' environment, before any BLAS call
        env = {**os.environ, **job_environment(), MARK: "1"}
        sys.stdout.flush()
        os.execve(
            sys.executable, [sys.executable, str(Path(__file__).resolve()), *sys.argv[1:]], env
        )
    from roadest import noise, vehicle
    from roadest.estimators import kalman

    road, car, rng = batch(args.samples, BATCH_LENGTH)
    a1 = noise.add_noise(vehicle.simulate(car, road, DT).sensors()["a1"], SNR_DB, rng)
    modal = kalman._smooth
    routes = {"modal": modal, "step by step": functools.partial(modal, max_cond=0.0)}
    out, cpu = {}, {}
    for name, smooth in routes.items():
        kalman._smooth = smooth
        try:
            out[name] = kalman.kalman_road(a1, DT, SPEED, vehicle.PAPER_CAR)
            times = []
            for _ in range(args.repeats):
                c0 = time.process_time()
                kalman.kalman_road(a1, DT, SPEED, vehicle.PAPER_CAR)
                times.append(time.process_time() - c0)
        finally:
            kalman._smooth = modal
        cpu[name] = float(np.median(times))
        print(f"{name}: {1e3 * cpu[name] / args.samples:.3f} ms CPU per sample")
    print(f"ratio: {cpu['step by step'] / cpu['modal']:.2f}")
    a, b = out["modal"][0], out["step by step"][0]
    rel = np.abs(a - b).max(axis=1) / np.abs(b).max(axis=1)
    print(f"road difference over max |road|: max {rel.max():.2e}, median {np.median(rel):.2e}")
    same = all(
        np.array_equal(out["modal"][1][k], out["step by step"][1][k]) for k in out["modal"][1]
    )
    print(f"gd_n0 and noise_std identical: {same}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
