"""Runs of the workflow in scratch copies of the project: the copy (with the exit hook), the
commands (``snakemake`` as ``make tables`` runs it, the Makefile's recipe), the environments
(the jobs' one for in-process figures, the user's one for Snakemake), and a measured run."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path

from .settings import COPY, ENV_MARK, ENV_ORIGINAL, HOOK, PROCLOG_VAR, ROOT, THREAD_VARS


def copy_project(dest: Path) -> Path:
    """The working tree's workflow, library, configs and Makefile in ``dest`` (made afresh),
    with the exit hook in ``dest/.bench-hook``."""
    if dest.exists():
        shutil.rmtree(dest)
    ignore = shutil.ignore_patterns("__pycache__", "*.egg-info", ".snakemake", ".pytest_cache")
    for item in COPY:
        src = ROOT / item
        (dest / item).parent.mkdir(parents=True, exist_ok=True)
        if src.is_dir():
            shutil.copytree(src, dest / item, ignore=ignore)
        elif src.exists():
            shutil.copy2(src, dest / item)
    hook = dest / ".bench-hook"
    hook.mkdir()
    shutil.copy2(HOOK, hook / "sitecustomize.py")
    return dest


def job_environment() -> dict[str, str]:
    """The environment of the workflow's jobs (roadest.study.design.JOB_ENVIRONMENT, one BLAS
    thread as Snakemake gives a 1-thread job), a user's own settings winning."""
    from roadest.study import design

    env = {**design.JOB_ENVIRONMENT, **dict.fromkeys(THREAD_VARS, "1")}
    return {k: os.environ.get(k, v) for k, v in env.items()}


def user_environment(environ: Mapping[str, str]) -> dict[str, str]:
    """``environ`` as the user had it before the benchmarks set the jobs' environment for
    their own measurements (so Snakemake starts as ``make tables`` starts it)."""
    env = dict(environ)
    for key, value in json.loads(env.pop(ENV_ORIGINAL, "{}")).items():
        if value is None:
            env.pop(key, None)
        else:
            env[key] = value
    env.pop(ENV_MARK, None)
    return env


def _cpu_busy() -> float:
    """Busy CPU seconds of the whole machine since boot (all processes), from /proc/stat."""
    try:
        with open("/proc/stat") as fh:
            fields = fh.readline().split()[1:]
    except OSError:
        return float("nan")
    ticks = [int(x) for x in fields]
    idle = ticks[3] + (ticks[4] if len(ticks) > 4 else 0)
    return (sum(ticks[:8]) - idle) / os.sysconf("SC_CLK_TCK")


def _hooked(env: dict[str, str], cwd: Path, proclog: Path) -> dict[str, str]:
    """``env`` with the exit hook of ``cwd/.bench-hook`` on PYTHONPATH, writing ``proclog``."""
    proclog.unlink(missing_ok=True)
    paths = [str(cwd / ".bench-hook"), *filter(None, [env.get("PYTHONPATH")])]
    return {**env, "PYTHONPATH": os.pathsep.join(paths), PROCLOG_VAR: str(proclog)}


def run_measured(cmd: Sequence[str], cwd: Path, name: str, hook: bool = True) -> dict:
    """Run ``cmd`` in ``cwd`` (output to ``cwd/bench-logs/name.{out,err}``) and measure it:
    wall time, and the CPU of the process and every descendant it waited for (the rusage
    ``os.wait4`` returns), the machine's busy CPU over the same time, the load average before.
    With ``hook``, every Python process of the run records its exit (``cwd/bench-logs/
    name.proc.jsonl``). ``RuntimeError`` with the end of its stderr if it fails."""
    logs = cwd / "bench-logs"
    logs.mkdir(exist_ok=True)
    proclog = logs / f"{name}.proc.jsonl"
    env = user_environment(os.environ)
    if (cwd / "scripts" / "roadest").is_dir():  # a copy of the project runs its own library
        env["PYTHONPATH"] = os.pathsep.join(
            filter(None, [str(cwd / "scripts"), env.get("PYTHONPATH")])
        )
    env = _hooked(env, cwd, proclog) if hook else env
    load, busy0, t0 = os.getloadavg(), _cpu_busy(), time.perf_counter()
    with open(logs / f"{name}.out", "w") as out, open(logs / f"{name}.err", "w") as err:
        proc = subprocess.Popen(list(cmd), cwd=cwd, env=env, stdout=out, stderr=err)
        _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    result = {
        "cmd": " ".join(cmd),
        "returncode": proc.returncode,
        "pid": proc.pid,
        "wall_s": wall,
        "cpu_s": usage.ru_utime + usage.ru_stime,
        "user_s": usage.ru_utime,
        "system_s": usage.ru_stime,
        "machine_cpu_s": _cpu_busy() - busy0,
        "load_before": load,
        "proclog": str(proclog) if hook else None,
        "stdout": str(logs / f"{name}.out"),
        "stderr": str(logs / f"{name}.err"),
    }
    if proc.returncode != 0:
        tail = (logs / f"{name}.err").read_text(errors="replace")[-3000:]
        raise RuntimeError(f"{result['cmd']} (in {cwd}) failed ({proc.returncode}):\n{tail}")
    return result


def snakemake_cmd(overlays: Sequence[Path], target: str = "tables", jobs: int = 2) -> list[str]:
    """The study's command, as ``make tables`` runs it (with ``--configfile`` overlays)."""
    cmd = [str(Path(sys.executable).with_name("snakemake")), "--profile", "profiles/default"]
    if overlays:  # one option with every file: a repeated --configfile keeps the last only
        cmd += ["--configfile", *(str(o) for o in overlays)]
    return cmd + [f"-j{jobs}", target]


def make_tables_cmd(overlays: Sequence[Path]) -> list[str]:
    """The Makefile's ``tables`` recipe in a scratch copy, with this checkout's virtualenv
    (``VENV``; its stamp is never remade, ``-o``) and, with overlays, ``SNAKEMAKE`` with
    their ``--configfile`` options."""
    venv = Path(sys.executable).parent.parent
    cmd = ["make", "--no-print-directory", "-o", str(venv / ".installed"), f"VENV={venv}"]
    if overlays:
        smk = snakemake_cmd(overlays)[:-2]  # without -j and the target: the recipe adds them
        cmd.append("SNAKEMAKE=" + " ".join(smk))
    return cmd + ["tables"]
