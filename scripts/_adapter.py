"""Shared plumbing of the Snakemake adapters (scripts/make_*.py): logging and the
library of this checkout on sys.path. Adapters hold no science: they read artifacts,
call roadest and write artifacts."""

from __future__ import annotations

import contextlib
import logging
import os
import sys
import time

HERE = os.path.dirname(os.path.realpath(__file__))
if HERE not in sys.path[:1]:
    sys.path.insert(0, HERE)


@contextlib.contextmanager
def logged(snakemake, name: str):
    """Log to the rule's log file; log any exception with its traceback, then re-raise.

    The first line gives the CPU the job's process spent before it (``start-up``: the
    interpreter, Snakemake's preamble, the adapter's imports), the last the job's wall time
    and CPU time so far (``make bench`` reads both)."""
    logging.basicConfig(
        filename=snakemake.log[0],
        filemode="w",
        level=logging.INFO,
        format="%(asctime)s %(levelname)s %(message)s",
        force=True,
    )
    log = logging.getLogger(name)
    logging.captureWarnings(True)
    t0, startup = time.perf_counter(), time.process_time()
    log.info("start %s: %s; start-up %.3f CPU s", name, dict(snakemake.wildcards.items()), startup)
    try:
        yield log
    except BaseException:
        log.exception("failed")
        raise
    log.info("done in %.3f s, %.3f CPU s", time.perf_counter() - t0, time.process_time())


def check_written(outputs, written, what: str) -> None:
    """Every declared output among the files ``what`` wrote; ``ValueError`` naming the rest."""
    missing = sorted(set(map(os.path.abspath, outputs)) - set(map(os.path.abspath, written)))
    if missing:
        raise ValueError(f"{what} did not write {missing}")


def expected(settings: dict, keys) -> dict:
    """The subset of a stage's settings an artifact's metadata must match."""
    return {k: settings[k] for k in keys}


GRID_KEYS = ("sample_start", "sample_stop", "shard")
"""Metadata every artifact carries about its samples."""


def read_roads(snakemake, n: int):
    """The rule's roads artifact (``n`` samples), checked against the roads stage's settings."""
    from roadest import io

    up = snakemake.params.roads
    return io.read_artifact(
        snakemake.input.roads,
        n,
        {"config_hash": up["hash"], **expected(up, GRID_KEYS + ("dx_m", "road_class"))},
        stage="roads",
        series=("road",),
    )
