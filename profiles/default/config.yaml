# Local runs on one machine: `snakemake --profile profiles/default tables` (make tables).
cores: 2
# The ILP scheduler slows badly past ~1000 jobs; the study plans a few thousand.
scheduler: greedy
# A killed run (SIGKILL, power loss) leaves jobs marked incomplete: redo them on resume.
rerun-incomplete: true
keep-going: false
printshellcmds: false
show-failed-logs: true
latency-wait: 5
# Snakemake's rate limiter wakes its scheduler once per timespan for every job started or
# ended so far (roadest.scheduling): a limit no local run reaches, over a long timespan, cuts
# the scheduler's own CPU from 65 to about 19 s on the default study. The Snakefile's
# onsuccess and onerror hooks end the wake-ups still pending, so the run exits at once.
max-jobs-per-timespan: "10000/30s"
