"""What the libraries cost to import: fresh processes importing one thing each."""

from __future__ import annotations

import os
import resource
import subprocess
import sys

import numpy as np

from .settings import ROOT

STARTUP_IMPORTS = {
    "interpreter": "pass",
    "every job (roadest.artifact_files: numpy, pyarrow)": "from roadest import artifact_files",
    "an estimates job": "from roadest.study import adapter; from roadest import estimators, artifact_files;"
    " from roadest.study import estimation, jobs; import scipy.signal, sklearn.decomposition",
    "scipy.signal": "import scipy.signal",
    "scikit-learn": "import sklearn.decomposition",
}
"""Imports timed in fresh processes: the estimates adapter's with the two libraries its
library loads (scipy.signal for scoring and the estimators, scikit-learn for ``ica``'s
FastICA), and each of those alone."""


def child_cpu(cmd: list[str], **kwargs) -> float:
    """CPU s (user + system) of running ``cmd`` to its end (further ``subprocess.run``
    keywords in ``kwargs``; its output is discarded). ``RuntimeError`` with the end of its
    stderr if it fails."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    proc = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, **kwargs)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode:
        tail = proc.stderr.decode(errors="replace")[-2000:]
        raise RuntimeError(f"{' '.join(map(str, cmd))} failed ({proc.returncode}):\n{tail}")
    return after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime


def bench_imports(repeats: int = 3) -> dict[str, float]:
    """Median CPU (user + system, s) of a fresh ``python -c`` running each of
    :data:`STARTUP_IMPORTS`, with scripts/ on the path, in this process's environment (the
    jobs' one)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT / "scripts")}
    out = {}
    for name, code in STARTUP_IMPORTS.items():
        runs = [child_cpu([sys.executable, "-c", code], env=env, cwd=ROOT) for _ in range(repeats)]
        out[name] = float(np.median(runs))
    return out
