"""How the workflows (the study's and the survey's) run under Snakemake's local scheduler.

Snakemake's job rate limiter (``--max-jobs-per-timespan``, ``100/1s`` unless set) makes its
scheduler wake up once per timespan after each pass of its loop, and every job that starts
or ends adds a pass: after ``k`` such events ``k`` wake-ups a timespan each stat every ready
job's inputs and select jobs again, so the scheduler's own CPU grows with the number of jobs
times the run's length (65 CPU s of the default study's 148 jobs at ``100/1s``, 19 s at a
30 s timespan, measured here). :data:`RATE_LIMIT` is the limit the workflows run with: a
count no local run reaches, over a long timespan. The wake-ups it leaves pending at the end
would keep the process alive until they fire (Python waits for them at exit), so the
workflows' ``onsuccess`` and ``onerror`` hooks end them (:func:`end_waits`).
"""

from __future__ import annotations

import threading

RATE_LIMIT = "10000/30s"
"""``--max-jobs-per-timespan`` of the local runs (profiles/default, ``roadest survey``)."""


def end_waits() -> int:
    """Cancel the pending wake-ups of a finished run (every ``threading.Timer`` not yet
    fired; Snakemake's scheduler starts no other), so that the process exits at once.

    Returns
    -------
    int
        The number of wake-ups cancelled.
    """
    timers = [t for t in threading.enumerate() if isinstance(t, threading.Timer)]
    for t in timers:
        t.cancel()
    return len(timers)
