"""The no-op re-run (section 3): the Makefile's ``tables`` recipe in a finished copy."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from .runner import make_tables_cmd, run_measured


def bench_noop(work: Path, overlays: Sequence[Path], repeats: int = 3) -> list[dict]:
    """The Makefile's ``tables`` recipe (flock, stale locks removed, snakemake) run
    ``repeats`` times in the finished copy ``work``: each run's
    :func:`~roadest_bench.runner.run_measured` figures, and ``nothing_to_do`` (Snakemake's
    output says it found nothing to do)."""
    runs = []
    for i in range(repeats):
        r = run_measured(make_tables_cmd(overlays), work, f"noop{i}", hook=False)
        text = Path(r["stdout"]).read_text() + Path(r["stderr"]).read_text()
        r["nothing_to_do"] = "Nothing to be done" in text
        runs.append(r)
    return runs
