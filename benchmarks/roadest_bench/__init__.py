"""roadest's benchmarks (``make bench``): measure, then rewrite benchmarks/README.md.

One run measures, each in its own module:

1. Per estimates job (one job per cell's shard runs every estimator): its overhead, the job's
   CPU (``cpu_time`` of its Snakemake benchmark file) minus the CPU its estimators took
   inside it (``compute_cpu_s`` in their estimates artifacts' metadata), and where the rest
   goes (the parts of the job's CPU in its job record, ``results/logs/<job>.json``)
   (:mod:`.study`, :mod:`.results`, :mod:`.analysis`).
2. The whole study from clean (``snakemake --profile profiles/default -j2 tables`` in a
   scratch copy of the working tree): wall time, CPU of Snakemake and all its jobs (the
   rusage ``os.wait4`` returns for the snakemake process, which includes every descendant it
   waited for), the estimators' compute, their ratios, CPU by stage, the realism study's
   share, peak job memory, size of results/ (:mod:`.study`).
3. The no-op re-run: the Makefile's ``tables`` recipe when nothing changed, median of 3
   (:mod:`.noop`).
4. Each estimator's cost per sample on the benchmark's batch, and ``vehicle.simulate``
   against per-sample ``scipy.signal.lsim`` (:mod:`.micro`); what the libraries cost to
   import (:mod:`.imports`).
5. Scale: the study's CPU at 500, 2000 and 5000 samples per cell on a reduced cell set, and
   one cell's cost and peak memory at road lengths of 140, 560 and 2240 m (:mod:`.scale`).
6. The ``roadest`` command on 700 m drives, with a place for ``roadest calibrate``
   (:mod:`.cli_timings`).

The machine (cores, CPU model, load, versions, git commit) is in :mod:`.machine`, the README
writer in :mod:`.readme` (one module per section), the measured runs in :mod:`.runner`.

Timings are read as data, never out of log text: Snakemake's benchmark files, the job
records every job writes beside its log, the artifacts' metadata, and the exit hook's
records. Snakemake's benchmark files sample a job's CPU and memory (every 0.5 s for 15 s,
every 30 s after that) and miss what the job spends after the last sample, its
interpreter's exit included. So every Python process of a measured run also records itself
at exit (``hook/sitecustomize.py``, copied into the scratch copy and on PYTHONPATH only for
the measured runs): its peak memory (VmHWM), its job's log path, and, with ``os.waitpid``
wrapped in ``os.wait4``, the rusage of each child it reaped. The exact CPU of a job is then
the rusage of the process Snakemake started for it (shell and script, start to exit),
reported beside the benchmark file's figure; Snakemake's own CPU is the study's minus its
children's.

The in-process figures (section 4) are measured in the jobs' environment (one BLAS thread,
``roadest.study.design.JOB_ENVIRONMENT``: the script re-executes itself with it); Snakemake runs
with the caller's environment.

Usage: ``python benchmarks/run.py [--skip-study] [--skip-scale] [--skip-cli] [--config
OVERLAY]`` (``--help`` for the sizes of the scale runs and the estimator batch).
"""
