"""Section 5 of the README: the study at several sample counts, one cell at several road
lengths."""

from __future__ import annotations

import numpy as np

from ..analysis import growth, is_linear
from ..settings import LENGTH_MARGIN_M, NONLINEAR, SCALE_CELL, TARGETS
from .fmt import ok

CELL_TEXT = (
    f"class {SCALE_CELL['road']}, {SCALE_CELL['param']} +-{SCALE_CELL['var_pct']} %,"
    f" {SCALE_CELL['speed_kmh']} km/h, {SCALE_CELL['snr_db']} dB"
)


def _linearity(g: dict, n0: int) -> str:
    odd = sorted(n for n in g if not is_linear(g[n], 1.0))
    if odd:
        return (
            f"Not linear (CPU per sample more than {NONLINEAR:.0%} away from the {n0}-sample"
            " case; below 1: fixed costs shared out over more samples, above 1: faster than"
            " linear) at: " + ", ".join(f"{n} samples ({g[n]:.2f})" for n in odd) + "."
        )
    if len(g) > 1:
        return f"Linear within {NONLINEAR:.0%} at every size."
    return "One size only: no growth measured."


def samples_lines(scale: dict) -> list[str]:
    """The reduced cell set at each sample count."""
    by_n = scale["by_n"]
    n0 = min(by_n)
    per = {n: r["run"]["cpu_s"] / r["samples"] for n, r in by_n.items()}
    comp = {n: r["compute_s"] / r["samples"] for n, r in by_n.items()}
    g, gc = growth(per), growth(comp)
    lines = [
        f"The study (`tables`, from clean, -j2) on a reduced cell set:"
        f" {len(scale['conditions'])} cell{'s' if len(scale['conditions']) != 1 else ''} ({CELL_TEXT}, under the conditions"
        f" {', '.join(scale['conditions'])}), shards of {scale['shard_size']} samples; the"
        " CPU is Snakemake's and its jobs' (`os.wait4`). Linear growth keeps the CPU per"
        " sample constant (ratio 1):",
        "",
        "| samples per cell | estimates jobs | jobs | wall (s) | CPU (s) | CPU ms per sample"
        f" | ratio to {n0} | estimators' ms per sample | ratio to {n0} |"
        " overhead per estimates job, median (s): benchmark file / exact |"
        " peak job memory (MB): `max_rss` / `VmHWM` |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for n, r in sorted(by_n.items()):
        lines.append(
            f"| {n} | {r['estimates_jobs']} | {r['jobs']} | {r['run']['wall_s']:.0f} |"
            f" {r['run']['cpu_s']:.0f} | {1e3 * per[n]:.1f} | {g[n]:.2f} |"
            f" {1e3 * comp[n]:.1f} | {gc[n]:.2f} | {r['overhead_median_s']:.2f} /"
            f" {r['overhead_exact_median_s']:.2f} | {r['peak_rss_mb']:.0f} /"
            f" {r['peak_rss_exact_mb']:.0f} |"
        )
    return [*lines, "", _linearity(g, n0), ""]


def _exact(by_l: dict) -> bool:
    return all("cpu_exact_s" in r["stages"] for r in by_l.values())


def _per_stage(by_l: dict, col: str) -> dict[str, dict[float, float]]:
    """Stage -> road length -> the stage's ``col`` in that run (NaN where it has none)."""
    stages = sorted(set().union(*(r["stages"].index for r in by_l.values())))
    return {
        st: {x: float(r["stages"][col].get(st, np.nan)) for x, r in by_l.items()} for st in stages
    }


def _table(series: dict, lengths: list[float], fmt: str) -> list[str]:
    """A stage x length table of values with their growth over the shortest length."""
    lines = ["| stage | " + " | ".join(f"{x:g} m" for x in lengths) + " |"]
    lines.append("| --- |" + " --- |" * len(lengths))
    for st, v in series.items():
        gl = growth(v)
        cells = [
            format(v[x], fmt) + ("" if x == lengths[0] else f" ({gl[x]:.2g}x)") for x in lengths
        ]
        lines.append(f"| {st} | " + " | ".join(cells) + " |")
    return lines


def _growth_note(series: dict, lengths: list[float]) -> list[str]:
    """Stages whose growth between the two longest roads is not linear."""
    if len(lengths) < 2:
        return []
    prev, last = lengths[-2], lengths[-1]
    odd = []
    for st, v in series.items():
        step = v[last] / v[prev] if v[prev] else np.nan
        if np.isfinite(step) and not is_linear(step, last / prev):
            odd.append(f"{st} ({step:.2g}x for {last / prev:.3g}x)")
    return [
        "",
        f"Growth between the two longest roads ({prev:g} -> {last:g} m, where the jobs'"
        f" fixed start-up weighs least) more than {NONLINEAR:.0%} away from linear: "
        + ("; ".join(odd) if odd else "none")
        + ".",
    ]


def length_lines(scale: dict) -> list[str]:
    """One cell at each road length: CPU per sample and peak memory by stage."""
    by_l = scale["by_length"]
    lengths = sorted(by_l)
    l0, exact = lengths[0], _exact(by_l)
    cpu_col, rss_col = ("cpu_exact_s", "rss_exact_mb") if exact else ("cpu_s", "max_rss_mb")
    series = {
        st: {x: v / by_l[x]["samples"] for x, v in vals.items()}
        for st, vals in _per_stage(by_l, cpu_col).items()
    }
    series["estimators' compute"] = {x: by_l[x]["compute_s"] / by_l[x]["samples"] for x in lengths}
    series["the whole run (os.wait4)"] = {
        x: by_l[x]["run"]["cpu_s"] / by_l[x]["samples"] for x in lengths
    }
    ms = {st: {x: 1e3 * y for x, y in v.items()} for st, v in series.items()}
    peak = max(float(r["stages"][rss_col].max()) for r in by_l.values())
    lim = TARGETS["peak_rss_mb"]
    return [
        f"One cell ({CELL_TEXT}, the paper's world), {scale['length_samples']} samples in one"
        f" shard, at road lengths of {', '.join(f'{x:g}' for x in lengths)} m (margins of"
        f" {LENGTH_MARGIN_M:g} m included). CPU per sample (ms) by stage"
        f" ({'the exact job CPU' if exact else 'the benchmark files'}), and in brackets its"
        f" ratio to the {l0:g} m case; linear growth is the ratio of the lengths"
        f" ({', '.join(f'{x / l0:.3g}' for x in lengths)}):",
        "",
        *_table(ms, lengths, ".1f"),
        *_growth_note(series, lengths),
        "",
        "Peak memory by stage (MB, the largest job's; "
        + ("its peak resident set, `VmHWM`" if exact else "`max_rss`")
        + f"), and in brackets its ratio to the {l0:g} m case:",
        "",
        *_table(_per_stage(by_l, rss_col), lengths, ".0f"),
        "",
        f"Largest job at any length: {peak:.0f} MB (target <= {lim:.0f} MB: {ok(peak, lim)}).",
        "",
    ]


def scale_lines(scale: dict) -> list[str]:
    """Section 5 from :func:`~roadest_bench.scale.bench_scale`'s figures."""
    lines = ["## 5. Scale", ""]
    if scale["by_n"]:
        lines += samples_lines(scale)
    if scale["by_length"]:
        lines += length_lines(scale)
    return lines
