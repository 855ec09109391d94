"""The benchmarks' exit hook: copied into a scratch copy of the project (``.bench-hook/``) and
put on PYTHONPATH for the measured runs only, so that every Python process of the run imports
it at start-up.

Every such process appends one JSON line at exit to the file named by the environment
variable ``ROADEST_BENCH_PROCLOG``: its own CPU time and peak memory (``VmHWM``), its
Snakemake job's log paths (a script job), and the CPU time of every child it reaped
(``os.waitpid`` is wrapped to call ``os.wait4``, which returns the child's rusage: the child's
whole life and its descendants'). A process that ends by ``os._exit`` (a job's adapter does,
once its outputs are written: ``roadest.study.adapter.run``) skips the exit handlers, so
``os._exit`` is wrapped to append the record first. Without the variable it does nothing.
"""

import atexit
import os
import sys

VAR = "ROADEST_BENCH_PROCLOG"
_PATH = os.environ.get(VAR)
_REAPED = {}


def _waitpid_rusage(pid, options):
    """``os.waitpid`` that keeps the reaped child's CPU (user + system, s)."""
    got, status, usage = os.wait4(pid, options)
    if got:
        _REAPED[got] = usage.ru_utime + usage.ru_stime
    return got, status


def _peak_mb():
    """The peak of this program's own resident memory (MB; ``ru_maxrss`` keeps the peak of
    the program before an exec), or None where /proc has no ``VmHWM``."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    except (OSError, ValueError):
        pass
    return None


def _record():
    """Append this process's record to the file ``$ROADEST_BENCH_PROCLOG``."""
    import json
    import resource
    import time

    me = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    smk = getattr(sys.modules.get("__main__"), "snakemake", None)
    try:
        rule, log = smk.rule, [str(p) for p in smk.log]
    except Exception:
        rule, log = None, []
    row = {
        "pid": os.getpid(),
        "ppid": os.getppid(),
        "argv": [str(a) for a in sys.argv[:2]],
        "cpu_s": me.ru_utime + me.ru_stime,
        "children_cpu_s": kids.ru_utime + kids.ru_stime,
        "maxrss_mb": me.ru_maxrss / 1024.0,
        "hwm_mb": _peak_mb(),
        "rule": rule,
        "log": log,
        "reaped": _REAPED,
        "end": time.time(),
    }
    fd = os.open(_PATH, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        os.write(fd, (json.dumps(row) + "\n").encode())
    finally:
        os.close(fd)


_EXIT = os._exit


def _exit_recorded(status):
    """``os._exit`` that appends this process's record first."""
    _record()
    _EXIT(status)


if _PATH:
    os.waitpid = _waitpid_rusage
    os._exit = _exit_recorded
    atexit.register(_record)
