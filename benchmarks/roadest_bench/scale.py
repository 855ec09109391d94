"""The scale runs (section 5): the study on a reduced cell set at several sample counts, and
one cell at several road lengths, each from clean in its own scratch copy."""

from __future__ import annotations

import copy
import shutil
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from .runner import copy_project, run_measured, snakemake_cmd
from .settings import LENGTH_MARGIN_M, ROOT, SCALE_CELL
from .study import analyse_run


def scale_overlay(
    base: Mapping, conditions: Sequence[str], n_samples: int, shard_size: int, **extra
) -> dict:
    """An overlay that reduces every study of ``base`` (the merged config) to the cell
    :data:`~roadest_bench.settings.SCALE_CELL` under each of ``conditions``, with
    ``n_samples`` per cell in shards of ``shard_size`` (and any further top-level keys in
    ``extra``). ``ValueError`` naming the conditions ``base`` does not define."""
    unknown = [c for c in conditions if c != "paper" and c not in (base.get("conditions") or {})]
    if unknown:
        raise ValueError(f"scale conditions {unknown} are not conditions of the config")
    cell = {
        "road_classes": [SCALE_CELL["road"]],
        "parameters": [SCALE_CELL["param"]],
        "variations_pct": [SCALE_CELL["var_pct"]],
        "speeds_kmh": [SCALE_CELL["speed_kmh"]],
        "snr_db": [SCALE_CELL["snr_db"]],
    }
    studies = {name: copy.deepcopy(cell) for name in base["studies"]}
    realism = "realism" if "realism" in studies else next(iter(studies))
    for name in studies:
        studies[name]["conditions"] = list(conditions) if name == realism else ["paper"]
    figure = {k: SCALE_CELL[k] for k in ("param", "var_pct", "speed_kmh", "snr_db")}
    return {
        "n_samples": n_samples,
        "shard_size": shard_size,
        "studies": studies,
        "figure_cell": figure,
        **extra,
    }


def merged_config(project: Path, overlays: Sequence[Path]) -> dict:
    """The project's config/config.yaml with the overlays merged over it, as Snakemake does."""
    from roadest import config

    cfg = config.read_yaml(project / "config" / "config.yaml")
    for o in overlays:
        cfg = config.merge(cfg, config.read_yaml(o))
    return cfg


def scale_summary(run: dict, a: dict) -> dict:
    """What the scale tables need of one run (``run``:
    :func:`~roadest_bench.runner.run_measured`; ``a``:
    :func:`~roadest_bench.study.analyse_run`)."""
    jobs = a["jobs"]
    exact = "overhead_exact_s" in jobs
    keep = ("stages", "samples", "compute_s", "jobs_cpu_s", "jobs_exact_s", "peak_rss_mb")
    return {
        "run": run,
        **{k: a[k] for k in keep},
        "peak_rss_exact_mb": a["peak_rss_exact_mb"],
        "jobs": len(a["bench"]),
        "estimates_jobs": len(jobs),
        "overhead_median_s": float(jobs["overhead_s"].median()),
        "overhead_exact_median_s": float(jobs["overhead_exact_s"].median()) if exact else np.nan,
        "results_mb": a["results_mb"],
    }


def bench_scale_run(work: Path, overlays: Sequence[Path], overlay: dict, keep: bool) -> dict:
    """One scale run from clean in ``work`` with ``overlay`` over ``overlays``."""
    import yaml

    copy_project(work)
    path = work / "bench-scale.yaml"
    path.write_text(yaml.safe_dump(overlay, sort_keys=False))
    run = run_measured(snakemake_cmd([*overlays, path]), work, "scale")
    out = scale_summary(run, analyse_run(work, run))
    if not keep:
        shutil.rmtree(work)
    return out


def bench_scale(
    work: Path,
    overlays: Sequence[Path],
    samples: Sequence[int],
    shard_size: int,
    conditions: Sequence[str],
    lengths: Sequence[float],
    length_samples: int,
    keep: bool,
) -> dict:
    """Section 5: the reduced cell set at each of ``samples`` per cell, and the paper's cell
    at each evaluated road length in ``lengths`` (m; margins of 20 m on top)."""
    base = merged_config(ROOT, overlays)
    by_n, by_length = {}, {}
    for n in samples:
        print(f"  scale: {n} samples per cell ...", flush=True)
        ov = scale_overlay(base, conditions, n, shard_size)
        by_n[n] = bench_scale_run(work / f"scale-n{n}", overlays, ov, keep)
        print(f"    {by_n[n]['run']['cpu_s']:.0f} CPU s", flush=True)
    for length in lengths:
        total = length + 2 * LENGTH_MARGIN_M
        print(f"  scale: {total:g} m roads ...", flush=True)
        extra = {"road_length_m": length, "margin_m": LENGTH_MARGIN_M}
        ov = scale_overlay(base, ["paper"], length_samples, length_samples, **extra)
        by_length[total] = bench_scale_run(work / f"scale-L{total:g}", overlays, ov, keep)
        print(f"    {by_length[total]['run']['cpu_s']:.0f} CPU s", flush=True)
    return {
        "by_n": by_n,
        "by_length": by_length,
        "shard_size": shard_size,
        "conditions": list(conditions),
        "length_samples": length_samples,
    }
