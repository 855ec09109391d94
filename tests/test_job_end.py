"""How jobs and runs end: an adapter's job (roadest.study.adapter.run) whose main returns exits
with status 0 at once, its log, timings and outputs complete, and one whose main raises exits
as Python does, with its traceback and a non-zero status; a workflow run with the profile's
long rate-limit timespan exits when its last job does, on success and on failure
(roadest.scheduling)."""

import json
import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
import yaml

from roadest import scheduling

ROOT = Path(__file__).resolve().parents[1]

SCRIPT = textwrap.dedent(
    """
    import atexit, sys, types
    from roadest.study import adapter as _adapter

    def main(snakemake):
        with _adapter.logged(snakemake, "probe") as log:
            with open(snakemake.output[0], "w") as f:
                f.write("x" * 100000)
            log.info("wrote %s", snakemake.output[0])
            if sys.argv[1] == "raise":
                raise ValueError("the probe fails")

    atexit.register(lambda: print("teardown ran"))
    snakemake = types.SimpleNamespace(
        log=[sys.argv[2] + "/job.log"], output=[sys.argv[2] + "/out.txt"], wildcards={"shard": "0"}
    )
    print("before the end", end="")  # unflushed: run must flush it
    _adapter.run(main, snakemake)
    print("after run")
    """
)


@pytest.mark.parametrize("mode", ["return", "raise"])
def test_run_ends_the_job_with_its_outputs_written(tmp_path, mode):
    proc = subprocess.run(
        [sys.executable, "-c", SCRIPT, mode, str(tmp_path)], capture_output=True, text=True
    )
    log = (tmp_path / "job.log").read_text()
    timings = json.loads((tmp_path / "job.json").read_text())
    assert (tmp_path / "out.txt").read_text() == "x" * 100000
    assert proc.stdout.startswith("before the end")
    assert "after run" not in proc.stdout
    if mode == "return":
        assert proc.returncode == 0, proc.stderr
        assert proc.stdout == "before the end"  # no teardown: atexit handlers do not run
        assert timings["ok"] and "done in" in log
    else:
        assert proc.returncode == 1
        assert "ValueError: the probe fails" in proc.stderr and "failed" in log
        assert not timings["ok"]
        assert "teardown ran" in proc.stdout  # the usual exit


SNAKEFILE = textwrap.dedent(
    """
    import roadest.scheduling

    rule all:
        input:
            expand("out/{i}.txt", i=range(4)),

    rule one:
        output:
            "out/{i}.txt",
        shell:
            "test {wildcards.i} != $ROADEST_PROBE_FAIL && echo {wildcards.i} > {output}"

    onsuccess:
        roadest.scheduling.end_waits()

    onerror:
        roadest.scheduling.end_waits()
    """
)


def test_the_profile_runs_with_the_rate_limit_of_the_library_and_the_workflows_end_it():
    profile = yaml.safe_load((ROOT / "profiles" / "default" / "config.yaml").read_text())
    assert profile["max-jobs-per-timespan"] == scheduling.RATE_LIMIT
    for snakefile in (ROOT / "Snakefile", ROOT / "workflow" / "survey" / "Snakefile"):
        text = snakefile.read_text()
        for hook in ("onsuccess", "onerror"):  # the hooks of SNAKEFILE below
            assert f"\n{hook}:\n    roadest.scheduling.end_waits()\n" in text, (snakefile, hook)


@pytest.mark.parametrize("fail", ["none", "2"])
def test_a_run_exits_when_its_last_job_does(tmp_path, fail):
    """With a rate-limit timespan of 300 s, the wake-ups the scheduler leaves pending would
    keep Snakemake alive for up to 300 s after its last job; the hooks end them."""
    (tmp_path / "Snakefile").write_text(SNAKEFILE)
    cmd = [sys.executable, "-m", "snakemake", "-j2", "--max-jobs-per-timespan", "10000/300s"]
    t0 = time.perf_counter()
    proc = subprocess.run(
        cmd, cwd=tmp_path, capture_output=True, text=True, timeout=120,
        env={**os.environ, "ROADEST_PROBE_FAIL": fail},
    )  # fmt: skip
    assert time.perf_counter() - t0 < 60
    done = sorted(p.name for p in (tmp_path / "out").glob("*.txt"))
    if fail == "none":
        assert proc.returncode == 0, proc.stderr[-2000:]
        assert done == ["0.txt", "1.txt", "2.txt", "3.txt"]
    else:
        assert proc.returncode != 0 and "2.txt" not in done
