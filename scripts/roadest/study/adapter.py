"""Shared plumbing of the Snakemake adapters (scripts/make_*.py): logging, timings, reading
an upstream artifact. Adapters hold no science: they read artifacts, call roadest and write
artifacts."""

from __future__ import annotations

import contextlib
import json
import logging
import os
import sys
import time

from .. import artifact_files
from .jobs import read_upstream


class JobLog(logging.LoggerAdapter):
    """The job's logger, with the CPU seconds of its parts (``parts``, filled by
    :meth:`part`), which go into the job's timings file."""

    def __init__(self, logger: logging.Logger):
        super().__init__(logger, {})
        self.parts: dict[str, float] = {}

    @contextlib.contextmanager
    def part(self, name: str):
        """Add the CPU time of the ``with`` block to part ``name``."""
        c0 = time.process_time()
        try:
            yield
        finally:
            self.parts[name] = self.parts.get(name, 0.0) + time.process_time() - c0


def timings_path(log_path: str) -> str:
    """The timings file beside a job's log: the same path with ``.json`` for ``.log``."""
    return os.path.splitext(log_path)[0] + ".json"


def write_json(path: str, data: dict) -> None:
    """Write ``data`` as JSON, never half-written (:func:`roadest.artifact_files.atomic_path`)."""
    with artifact_files.atomic_path(path) as tmp, open(tmp, "w") as f:
        json.dump(data, f, indent=1, sort_keys=True)


@contextlib.contextmanager
def logged(snakemake, name: str):
    """Log to the rule's log file; log any exception with its traceback, then re-raise.

    The first line gives the CPU the job's process spent before it (``start-up``: the
    interpreter, Snakemake's preamble, the adapter's imports), the last the job's wall time
    and CPU time so far. Beside the log, a JSON file (:func:`timings_path`) holds the same
    numbers and the CPU seconds of the job's parts: ``stage``, ``wildcards``,
    ``startup_cpu_s``, ``wall_s``, ``cpu_s``, ``parts_cpu_s`` and ``ok``."""
    logging.basicConfig(
        filename=snakemake.log[0],
        filemode="w",
        level=logging.INFO,
        format="%(asctime)s %(levelname)s %(message)s",
        force=True,
    )
    log = JobLog(logging.getLogger(name))
    logging.captureWarnings(True)
    t0, startup = time.perf_counter(), time.process_time()
    wildcards = dict(snakemake.wildcards.items())
    log.info("start %s: %s; start-up %.3f CPU s", name, wildcards, startup)
    ok = False
    try:
        yield log
        ok = True
    except BaseException:
        log.exception("failed")
        raise
    finally:
        wall, cpu = time.perf_counter() - t0, time.process_time()
        if ok:
            log.info("done in %.3f s, %.3f CPU s", wall, cpu)
        timings = {"stage": name, "wildcards": wildcards, "startup_cpu_s": startup}
        timings |= {"wall_s": wall, "cpu_s": cpu, "parts_cpu_s": log.parts, "ok": ok}
        write_json(timings_path(snakemake.log[0]), timings)


def run(main, snakemake) -> None:
    """Run an adapter's ``main(snakemake)``, then end the job's process at once.

    Once ``main`` returns, the job's outputs, log and timings are written and closed
    (:func:`logged`, :func:`roadest.artifact_files.write_artifact`): what the interpreter
    would do next is tear down every module of numpy, scipy, scikit-learn and pyarrow and
    free the job's arrays, work nobody reads (about 0.4 CPU s with an estimates job's
    imports, measured here; a median estimates job's CPU after its adapter fell from 0.60 to
    0.21 s, benchmarks/README.md). So the logging is shut down, the standard streams are
    flushed and the process exits with status 0 without it (``os._exit``). An exception in
    ``main`` propagates as usual: its traceback, and a non-zero exit status.
    """
    main(snakemake)
    logging.shutdown()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)


def check_written(outputs, written, what: str) -> None:
    """Every declared output among the files ``what`` wrote; ``ValueError`` naming the rest."""
    missing = sorted(set(map(os.path.abspath, outputs)) - set(map(os.path.abspath, written)))
    if missing:
        raise ValueError(f"{what} did not write {missing}")


def read_roads(snakemake, n: int):
    """The rule's roads artifact (``n`` samples), checked against the roads stage's settings."""
    return read_upstream(
        snakemake.input.roads, snakemake.params.roads, n, "roads", ("dx_m", "road_class"),
        series=("road",),
    )  # fmt: skip
