# roadest: the robustness study of road profile estimation under uncertainty.
#   snakemake --profile profiles/default tables    (Tables 3 to 8 and errors.parquet)
#   snakemake --profile profiles/default figures
#   snakemake --profile profiles/default results_page   (docs/results.md)
#   snakemake --report results/report.html
from snakemake.utils import min_version

import roadest.scheduling

min_version("9.0")


configfile: "config/config.yaml"


report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"


wildcard_constraints:
    road=WILDCARDS["road"],
    cond=WILDCARDS["cond"],
    param=WILDCARDS["param"],
    var=WILDCARDS["var"],
    speed=WILDCARDS["speed"],
    snr=WILDCARDS["snr"],
    estimator=WILDCARDS["estimator"],
    shard=WILDCARDS["shard"],


include: "workflow/rules/roads.smk"
include: "workflow/rules/responses.smk"
include: "workflow/rules/truth.smk"
include: "workflow/rules/noise.smk"
include: "workflow/rules/estimates.smk"
include: "workflow/rules/errors.smk"
include: "workflow/rules/tables.smk"
include: "workflow/rules/figures.smk"
include: "workflow/rules/report.smk"


# End the scheduler's pending wake-ups, so that the run exits when its last job does
# (roadest.scheduling: the profile's long rate-limit timespan).
onsuccess:
    roadest.scheduling.end_waits()


onerror:
    roadest.scheduling.end_waits()


rule all:
    default_target: True
    input:
        rules.tables.output,
        rules.figures.output,
