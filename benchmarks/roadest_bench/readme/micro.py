"""Section 4 of the README: the estimators' cost per sample and the quarter-car simulation."""

from __future__ import annotations

from ..settings import BATCH_LENGTH, DT, SNR_DB, SPEED, TARGETS, VARIATION
from .fmt import ok


def _goals(r: dict) -> str:
    """The targets an estimator's row is judged by, with their verdicts."""
    if r["with_fits"]:
        return ""
    goals = []
    if r["estimator"] in TARGETS["ms_per_sample"]:
        lim = TARGETS["ms_per_sample"][r["estimator"]]
        goals.append(f"<= {lim:g} ms, speed goal ({ok(r['ms_per_sample'], lim)})")
    if r["estimator"] == "adaptive":
        lim = TARGETS["adaptive_ceiling_ms_per_sample"]
        goals.append(f"<= {lim:g} ms, ceiling to stay in the study ({ok(r['ms_per_sample'], lim)})")
    return "; ".join(goals)


def estimator_lines(est: list[dict]) -> list[str]:
    """The estimators' table (:func:`~roadest_bench.micro.bench_estimators`)."""
    samples, steps = (est[0]["samples"], est[0]["steps"]) if est else (0, 0)
    lines = [
        "## 4. Estimators and the quarter-car simulation",
        "",
        f"Cost per sample on a batch of {samples} class C runs of {BATCH_LENGTH:.0f} m at"
        f" {SPEED:.0f} m/s, dt = {DT * 1e3:.0f} ms ({steps} steps), {SNR_DB} dB on a1, a2 and"
        f" deflection, the paper's car +-{VARIATION:.0%} on m1, k1, c1; one process with the"
        " jobs' environment (one BLAS thread, the workflow's malloc settings); median of 2"
        " calls after a first one. The targets are judged on CPU time (equal to wall time on"
        " an idle machine with one thread):",
        "",
        "| estimator | CPU (s) | CPU ms per sample | wall ms per sample | target |",
        "| --- | --- | --- | --- | --- |",
    ]
    for r in est:
        lines.append(
            f"| {r['label']} | {r['cpu_s']:.2f} | {r['ms_per_sample']:.1f} |"
            f" {r['wall_ms_per_sample']:.1f} | {_goals(r)} |"
        )
    return [*lines, ""]


def simulate_lines(sim: dict) -> list[str]:
    """The simulation's table (:func:`~roadest_bench.micro.bench_simulate`)."""
    goal = TARGETS["simulate_speedup"]
    return [
        f"Quarter-car simulation: {sim['samples']} samples x 100 m at 15 m/s, dt = 1 ms"
        f" ({sim['steps']} steps), m1, k1, c1 varied per sample; median of {sim['repeats']}"
        " runs after a first one (wall time):",
        "",
        "| route | time (s) |",
        "| --- | --- |",
        f"| `vehicle.simulate` (Newmark, vectorised over samples) | {sim['simulate_s']:.2f} |",
        f"| per-sample `scipy.signal.lsim` (timed on {sim['lsim_timed_samples']} samples,"
        f" scaled) | {sim['lsim_s']:.1f} |",
        "",
        f"Speed-up: **{sim['ratio']:.0f}x** (goal: at least {goal:.0f}x:"
        f" {'met' if sim['ratio'] >= goal else '**missed**'}). The first call"
        f" of simulate in a process took {sim['simulate_first_s']:.2f} s"
        f" ({sim['ratio_first']:.0f}x): it also pays for the first touch of its output memory.",
        "",
    ]
