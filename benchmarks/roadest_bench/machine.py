"""The machine a benchmark ran on: cores, CPU model, memory, load, versions, git commit."""

from __future__ import annotations

import datetime
import os
import platform
import subprocess
from importlib import metadata as importlib_metadata
from pathlib import Path

from .settings import PACKAGES, ROOT


def _cpu_model() -> str:
    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return model


def _git(*args) -> str:
    proc = subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True)
    return proc.stdout.strip() if proc.returncode == 0 else "unknown"


def machine() -> dict:
    """Cores, CPU model, memory (GiB), load average now, Python and package versions, git
    commit and the number of modified tracked files, the date."""
    versions = {}
    for pkg in PACKAGES:
        try:
            versions[pkg] = importlib_metadata.version(pkg)
        except importlib_metadata.PackageNotFoundError:
            versions[pkg] = "absent"
    changed = [x for x in _git("status", "--porcelain", "--untracked-files=no").splitlines() if x]
    return {
        "cores": os.cpu_count(),
        "cpu_model": _cpu_model(),
        "memory_gib": os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30,
        "arch": platform.machine(),
        "python": platform.python_version(),
        "versions": versions,
        "commit": _git("rev-parse", "--short=12", "HEAD"),
        "modified_files": len(changed),
        "load": os.getloadavg(),
        "date": datetime.datetime.now().isoformat(timespec="minutes"),
    }
