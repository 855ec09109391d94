"""Snakemake adapter of the estimates stage: every estimator of the study on one shard of a
cell, in one job.

The job reads the cell's observations (the noisy signals of the configured sensors, or for a
clean cell with the ideal recorder its clean responses), its true vehicle and its true road
once, and runs each estimator in turn on blocks of :data:`BLOCK` samples read from float32
views of the stored series: each block is widened to float64 once and shown to every
estimator (an oracle also gets the true road), and the band-passed true road, which scoring
needs for every estimator, is computed once per block. A block that raises is retried sample
by sample; a sample that still raises is flagged (its road is zeros), so one bad sample never
stops the study. An estimator that reuses another's fits (``ica_oracle``: ``ica``'s FastICA
fits) gets them from that estimator's results of the same samples.

Each estimator's results are three artifacts, the same as one job per estimator would write:

- the errors shard (one row per sample, ``roadest.io.ERRORS_COLUMNS``: every metric, IRI and
  ISO 8608 class against the true road of the truth artifact, :func:`roadest.study.sample_errors`);
- the estimates artifact: every sample's flag, convergence and per-sample diagnostics
  (``info_*``), and the CPU time the estimator took (``compute_cpu_s``) and its scoring took
  (``scoring_cpu_s``), without the road series;
- the examples artifact: the first sample's estimated road (for the figures).

They are declared ``update()`` outputs, so Snakemake leaves them in place when the job runs
again: an estimator whose three artifacts already carry the settings digest it would write
now (its settings, its code's digest, its upstream's digests) is not run again, and its
artifacts are left as they are. So editing one estimator's source re-runs every cell's job,
but each job computes that estimator only. A profile whose fitted Gd(n0) is not positive (a
flagged estimate is all zeros) has no class: ``class_est`` is the empty string.

The log's first line gives the job's start-up CPU and its last lines the CPU of each part:
reading, the true road's band-pass, estimating, scoring, writing (``make bench`` reads them).
"""

import os
import sys
import time

import numpy as np
import scipy.signal  # noqa: F401  scoring's band-pass: loaded with the job, not in its first block

sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))  # this checkout's library first
import _adapter  # noqa: E402
from roadest import estimators, io, metrics, study, vehicle  # noqa: E402


def _estimate(name, observed, dt, speed, car, truth, log, fit=None):
    """``estimate_with_info`` on a block of samples (``fit``: another estimator's per-sample
    fits to reuse, or None); a block that raises is retried sample by sample, and a sample
    that still raises is flagged (zero road, not converged)."""
    try:
        return estimators.estimate_with_info(
            name, observed, dt, speed, car, truth, **({} if fit is None else {"fit": fit})
        )
    except (ArithmeticError, np.linalg.LinAlgError, RuntimeError, ValueError) as exc:
        log.warning("block failed (%s: %s); retrying sample by sample", type(exc).__name__, exc)
    n, length = next(iter(observed.values())).shape
    road = np.zeros((n, length))
    info = {"flag": np.ones(n, bool), "converged": np.zeros(n, bool)}
    for j in range(n):
        try:
            r, inf = estimators.estimate_with_info(
                name,
                {k: v[j : j + 1] for k, v in observed.items()},
                dt,
                speed,
                car,
                None if truth is None else truth[j : j + 1],
                **({} if fit is None else {"fit": {k: v[j : j + 1] for k, v in fit.items()}}),
            )
        except (ArithmeticError, np.linalg.LinAlgError, RuntimeError, ValueError) as exc:
            log.warning(
                "sample row %d of the block failed (%s: %s): flagged", j, type(exc).__name__, exc
            )
            continue
        road[j] = r[0]
        info["flag"][j] = bool(np.asarray(inf["flag"])[0])
        info["converged"][j] = bool(np.asarray(inf.get("converged", [True]))[0])
    return road, info


BLOCK = estimators.CHUNK
"""Samples estimated and scored at a time on the default run's length (fewer on longer runs,
:func:`roadest.study.block_rows`): the job's memory is the float32 inputs plus one block's
float64 work, whatever the shard size (each sample's estimate does not depend on its block,
so the results do not change)."""
UNITS = {
    "relative_error": "%",
    "rms_error": "%",
    "gd_error": "%",
    "iri_true": "m/km",
    "iri_est": "m/km",
    "iri_error": "%",
    "m1": "kg",
    "k1": "N/m",
    "c1": "N s/m",
    "var_pct": "%",
    "speed_kmh": "km/h",
    "snr_db": "dB",
}


def errors_frame(s, est, resp, truth, m) -> dict:
    """The errors shard: the cell keys of settings ``s``, each sample's metrics ``m``, the
    estimator's flags (``est``), the true vehicle (``resp``) and the true road's IRI and
    class (``truth``), as arrays in the columns of :data:`roadest.io.ERRORS_COLUMNS`."""
    n = len(est["sample"])
    keys = {
        "road_class": s["road_class"],
        "condition": s["condition"],
        "param": s["param"],
        "sensors": s["sensors_label"],
        "estimator": s["estimator"],
    }
    numbers = {"var_pct": s["var_pct"], "speed_kmh": s["speed_kmh"], "snr_db": s["snr_db"]}
    frame = {
        **{k: np.full(n, v) for k, v in keys.items()},
        **{k: np.full(n, float(v)) for k, v in numbers.items()},
        "oracle": np.full(n, bool(s["oracle"])),
        "sample": est["sample"].astype(np.int64),
        "shard": est["shard"].astype(np.int64),
        **{name: np.asarray(m[name], float).reshape(n) for name in metrics.NAMES},
        "flag": est["flag"],
        "converged": est["converged"],
        "bounded": resp["bounded"].astype(bool),
        **{k: resp[k].astype(float) for k in ("m1", "k1", "c1")},
        "iri_true": truth["iri_true"].astype(float),
        "iri_est": m["iri_est"],
        "iri_error": m["iri_error"],
        "class_true": truth["class_true"].astype(str),
        "class_est": np.asarray(m["class_est"]).astype(str),
        "class_hit": np.asarray(m["class_hit"], bool),
    }
    return {k: frame[k] for k in io.ERRORS_COLUMNS}


def _current(path: str, digest: str) -> bool:
    """True if ``path`` is a complete artifact written with the settings digest ``digest``."""
    if not os.path.exists(path):
        return False
    try:
        return io.read_meta(path).get("config_hash") == digest
    except ValueError:  # unreadable or foreign: made again
        return False


def _is_diagnostic(key: str, x: np.ndarray) -> bool:
    """An entry of an estimator's ``info`` that is stored as ``info_<key>``: numeric, one value
    per sample, and not the flag or the convergence."""
    return key not in ("flag", "converged") and x.ndim == 1 and x.dtype.kind in "biuf"


def _frame(samples: dict, infos: list[dict]) -> dict:
    """The estimates artifact's columns: sample, shard, flag, converged and every numeric
    per-sample diagnostic as ``info_<name>`` (NaN for a block that failed and has none)."""
    frame = {"sample": samples["sample"], "shard": samples["shard"]}
    for key in ("flag", "converged"):
        frame[key] = np.concatenate([np.asarray(b[key], bool) for b in infos])
    for key in dict.fromkeys(k for b in infos for k in b if k not in ("flag", "converged")):
        blocks = [np.asarray(b.get(key, np.full(len(b["flag"]), np.nan))) for b in infos]
        if all(_is_diagnostic(key, x) for x in blocks):
            frame[f"info_{key}"] = np.concatenate(blocks).astype(float)
    return frame


def _fits(frame: dict) -> dict:
    """The per-sample fits an estimator's stored results hold (its ``info_*`` columns)."""
    return {k[len("info_") :]: v for k, v in frame.items() if k.startswith("info_")}


def _block_fits(info: dict) -> dict:
    """The same fits from an estimator's ``info`` of one block, as they would be stored."""
    arrays = {k: np.asarray(v) for k, v in info.items()}
    return {k: x.astype(float) for k, x in arrays.items() if _is_diagnostic(k, x)}


def main(snakemake):
    p = snakemake.params
    names = list(p.estimators)
    outputs = {
        e: {"errors": err, "estimates": est, "examples": ex}
        for e, err, est, ex in zip(
            names, snakemake.output.errors, snakemake.output.estimates, snakemake.output.examples
        )
    }
    up, resp_up, truth_up = p.observed, p.responses, p.truth
    with _adapter.logged(snakemake, "estimates") as log:
        s0 = p.settings[names[0]]
        n = s0["sample_stop"] - s0["sample_start"]
        todo = [
            e
            for e in names
            if not (
                _current(outputs[e]["estimates"], p.settings[e]["hash"])
                and _current(outputs[e]["examples"], p.settings[e]["hash"])
                and _current(outputs[e]["errors"], p.errors[e]["hash"])
            )
        ]
        log.info("to estimate: %s; up to date: %s", todo, [e for e in names if e not in todo])
        if not todo:
            return
        c_read = time.process_time()
        grid = _adapter.GRID_KEYS + ("dt", "speed_kmh")
        # a clean cell with the ideal recorder observes the responses themselves
        clean = snakemake.input.observed == snakemake.input.responses
        used = tuple(
            k for k in s0["sensors"] if any(k in estimators.get(e).uses for e in todo)
        )  # only what the estimators to run read
        obs = io.read_artifact(
            snakemake.input.observed,
            n,
            {
                "config_hash": up["hash"],
                **_adapter.expected(up, grid if clean else grid + ("snr_db",)),
            },
            stage="responses" if clean else "noisy",
            series=used,
            only=True,
        )
        resp = (
            obs
            if clean
            else io.read_artifact(
                snakemake.input.responses,
                n,
                {
                    "config_hash": resp_up["hash"],
                    **_adapter.expected(resp_up, _adapter.GRID_KEYS + ("speed_kmh",)),
                },
                stage="responses",
                only=True,
            )
        )
        truth = io.read_artifact(
            snakemake.input.truth,
            n,
            {
                "config_hash": truth_up["hash"],
                **_adapter.expected(truth_up, grid + ("band_cycles_per_m", "margin_m")),
            },
            stage="truth",
            series=("road",),
            only=True,
        )
        # float32 views of the Arrow buffers; each block is widened to float64 when it is used
        observed = {k: obs.series(k, np.float32) for k in used}
        true = truth.series("road", np.float32)
        samples, r, t = obs.columns(), resp.columns(), truth.columns()
        cpu_read = time.process_time() - c_read
        if not (
            np.array_equal(samples["sample"], r["sample"])
            and np.array_equal(samples["sample"], t["sample"])
        ):
            raise ValueError(
                f"{snakemake.input.observed}, {snakemake.input.responses} and {snakemake.input.truth} hold different samples"
            )
        # the fits an estimator to run reuses, from an estimator that is up to date
        stored_fits = {}
        for e in todo:
            src = estimators.get(e).fit_from
            if src is not None and src not in todo:
                cols = io.read_artifact(
                    outputs[src]["estimates"], n, {"config_hash": p.settings[src]["hash"]}
                ).columns()
                if not np.array_equal(cols["sample"], samples["sample"]):
                    raise ValueError(f"{outputs[src]['estimates']} holds other samples")
                stored_fits[src] = _fits(cols)
        car = vehicle.QuarterCar(**s0["nominal_car"])
        speed = s0["speed_kmh"] * study.KMH
        es0 = p.errors[names[0]]
        band, margin, dt = tuple(es0["band_cycles_per_m"]), es0["margin_m"], es0["dt"]
        w = study.central_window(true.shape[-1], dt, speed, margin)
        infos = {e: [] for e in todo}
        parts = {e: [] for e in todo}
        example, cpu, scoring = {}, dict.fromkeys(todo, 0.0), dict.fromkeys(todo, 0.0)
        cpu_truth = 0.0
        block = min(BLOCK, study.block_rows(true.shape[-1]))
        for i in range(0, n, block):
            rows = slice(i, min(i + block, n))
            true_b = true[rows].astype(np.float64)
            obs_b = {k: v[rows].astype(np.float64) for k, v in observed.items()}
            c0 = time.process_time()
            band_true = metrics.bandpass(true_b, dt, speed, band)[:, w]
            cpu_truth += time.process_time() - c0
            t_b = {k: v[rows] for k, v in t.items()}
            for e in todo:
                est = estimators.get(e)
                src, fit = est.fit_from, None  # the fits it reuses: stored, or this block's
                if src in stored_fits:
                    fit = {k: v[rows] for k, v in stored_fits[src].items()}
                elif src is not None:
                    fit = _block_fits(infos[src][-1])
                c0 = time.process_time()
                road, info = _estimate(
                    e,
                    {k: v for k, v in obs_b.items() if k in est.uses},
                    dt,
                    speed,
                    car,
                    true_b if est.oracle else None,
                    log,
                    fit,
                )
                c1 = time.process_time()
                cpu[e] += c1 - c0
                with np.errstate(divide="ignore", invalid="ignore"):
                    parts[e].append(
                        study.sample_errors(
                            true_b, road, dt, speed, band, margin, t_b, band_true=band_true
                        )
                    )
                scoring[e] += time.process_time() - c1
                infos[e].append(info)
                example.setdefault(e, road[:1])
        c_write = time.process_time()
        for e in todo:
            s, es = p.settings[e], p.errors[e]
            frame = _frame(samples, infos[e])
            meta = {
                **s,
                "stage": "estimates",
                "config_hash": s["hash"],
                "compute_cpu_s": cpu[e],
                "scoring_cpu_s": scoring[e],
                "units": {"road": "m", "compute_cpu_s": "s", "scoring_cpu_s": "s"},
            }
            io.write_artifact(frame, outputs[e]["estimates"], meta)
            first = {k: v[: min(n, 1)] for k, v in frame.items()}
            io.write_artifact(
                first,
                outputs[e]["examples"],
                {**meta, "stage": "examples"},
                series={"road": example[e]},
            )
            m = {k: np.concatenate([q[k] for q in parts[e]]) for k in parts[e][0]}
            errors = errors_frame(es, frame, r, t, m)
            io.write_artifact(
                errors,
                outputs[e]["errors"],
                {**es, "stage": "errors", "config_hash": es["hash"], "units": UNITS},
            )
            log.info(
                "%s on %d samples: %d flagged; mean relative_error %.3f %%; %.2f CPU s",
                e,
                n,
                int(frame["flag"].sum()),
                float(np.nanmean(errors["relative_error"])),
                cpu[e],
            )
        log.info(
            "CPU s: reading %.3f, the true road's band-pass %.3f, estimating %.3f, scoring %.3f,"
            " writing %.3f",
            cpu_read,
            cpu_truth,
            sum(cpu.values()),
            sum(scoring.values()),
            time.process_time() - c_write,
        )


main(snakemake)  # noqa: F821
