"""Snakemake adapter of the figures target.

Reads the errors table and shard 0 of the figure cell (config ``figure_cell``) for every
road class: its roads (spatial), true road on the time grid (truth) and observed (noisy)
signals, and each estimator's first estimate (examples); sample 0 of each is drawn in Figs. 4 and 5, every road of the shard in the PSD
figure.
"""

import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))  # this checkout's library first
import _adapter  # noqa: E402
from roadest import io, metrics, report, units  # noqa: E402


def main(snakemake):
    p = snakemake.params
    with _adapter.logged(snakemake, "figures") as log:
        errors = io.read_artifact(snakemake.input.errors, stage="errors").frame()
        samples = {"observed": {}, "profiles": {}, "roads": {}}
        for road in p.classes:
            roads = io.read_artifact(
                snakemake.input[f"roads_{road}"], stage="roads", series=("road",)
            )
            samples["roads"][road] = (roads.meta["dx_m"], roads.series("road"))
            obs = io.read_artifact(snakemake.input[f"observed_{road}"], series=("a1",), only=True)
            dt = obs.meta["dt"]
            a1 = obs.series("a1")[0]
            samples["observed"][road] = (np.arange(a1.size) * dt, a1)
            resp = io.read_artifact(
                snakemake.input[f"truth_{road}"], stage="truth", series=("road",), only=True
            )
            true = resp.series("road")[0]
            speed = resp.meta["speed_kmh"] * units.KMH
            x = np.arange(true.size) * speed * dt
            keep = (x >= p.margin_m) & (x <= x[-1] - p.margin_m)
            band_true = metrics.bandpass(true, dt, speed, tuple(p.band))  # what the metric compares
            for e in p.estimators:
                est = io.read_artifact(
                    snakemake.input[f"examples_{road}_{e}"],
                    stage="examples",
                    series=("road",),
                    only=True,
                )
                band_est = metrics.bandpass(est.series("road")[0], dt, speed, tuple(p.band))
                samples["profiles"][(road, e)] = (x[keep], band_true[keep], band_est[keep])
        samples["profiles_note"] = (
            f"First sample of each road, band-limited to {p.band[0]:g}-{p.band[1]:g} cycles/m"
            f" (the metric's band), central window"
        )
        outdir = os.path.dirname(snakemake.output[0])
        written = report.write_figures(
            errors,
            samples,
            p.studies,
            outdir,
            p.headline_metric,
            tuple(p.band),
            conditions=p.conditions,
        )
        _adapter.check_written(snakemake.output, written, "report.write_figures")
        log.info("%d figure files", len(written))


main(snakemake)  # noqa: F821
