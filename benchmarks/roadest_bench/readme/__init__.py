"""benchmarks/README.md from a report (:func:`render`): one module per section."""

from __future__ import annotations

from ..settings import LOAD_WARNING
from .cli import cli_lines
from .fmt import fmt_load
from .micro import estimator_lines, simulate_lines
from .scale import scale_lines
from .study import study_lines

PROFILING = """## Profiling one job

Snakemake writes each `script:` job to `.snakemake/scripts/` and deletes it afterwards; keep
it and run it under a profiler (it reads the same inputs and writes the same outputs):

```
snakemake --profile profiles/default -j1 --forcerun estimates --allowed-rules estimates \\
    --skip-script-cleanup -- results/data/errors/road~C/cond~paper/param~mkc/var~60/speed~54/snr~9.5/estimator~ica/shard~0.parquet
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1  # as Snakemake sets them for a 1-thread job
.venv/bin/python -m cProfile -s cumtime .snakemake/scripts/tmp*.make_estimates.py | head -40
/usr/bin/time -f "%e s wall, %U s user, %S s system, %M KB" .venv/bin/python .snakemake/scripts/tmp*.make_estimates.py
```

(`py-spy record -p <pid>` on the running `snakemake` shows the scheduler's own time.) On this
machine the system time of a job is mostly the first touch of fresh memory: compare it with
the user time before optimising arithmetic."""


def machine_lines(report: dict) -> list[str]:
    """The title, the command, the machine, and the warnings about load and overlays."""
    m = report["machine"]
    modified = (
        f" with {m['modified_files']} modified tracked files (the working tree as it was was"
        " measured)"
        if m["modified_files"]
        else ""
    )
    lines = [
        "# roadest benchmarks",
        "",
        f"Measured by `make bench` (`{report['command']}`) on {m['date']}.",
        "",
        "## The machine",
        "",
        f"{m['cores']} cores ({m['cpu_model']}, {m['arch']}), {m['memory_gib']:.0f} GiB memory;"
        f" Python {m['python']}, "
        + ", ".join(f"{k} {v}" for k, v in m["versions"].items())
        + f"; git commit {m['commit']}{modified}. Load average (1 / 5 / 15 min) at the start:"
        f" {fmt_load(m['load'])}.",
        "",
    ]
    if m["load"][0] > LOAD_WARNING:
        lines += [
            f"**Warning: the 1-minute load average was {m['load'][0]:.2f} at the start (above"
            f" {LOAD_WARNING:.1f}): other processes shared the machine, so wall times (and,"
            " through contention for caches and memory, CPU times) are not to be trusted.**",
            "",
        ]
    if report.get("config"):
        lines += [
            f"**The study and the scale runs used the overlay `{report['config']}` over the"
            " default config: not the default study.**",
            "",
        ]
    return lines


def render(report: dict) -> str:
    """benchmarks/README.md from a report (:func:`roadest_bench.main.main` collects it;
    ``study``, ``scale`` and ``cli`` may be missing: their sections say so)."""
    study, scale = report.get("study"), report.get("scale")
    lines = machine_lines(report)
    if study is None:
        lines += ["## The study", "", "Not measured in this run (`--skip-study`).", ""]
    else:
        lines += study_lines(study, report["estimators"], report)
    lines += estimator_lines(report["estimators"]) + simulate_lines(report["simulate"])
    if scale is None:
        lines += ["## 5. Scale", "", "Not measured in this run (`--skip-scale`).", ""]
    else:
        lines += scale_lines(scale)
    lines += cli_lines(report.get("cli"))
    lines += PROFILING.splitlines()
    return "\n".join(lines) + "\n"
