rule results_page:
    """docs/results.md: the study's headline statistics, generated from the errors table
    (the one place the README and docs link to for the study's numbers)."""
    input:
        errors="results/tables/errors.parquet",
        lib=lib_sources("results"),
        adapter="scripts/make_results.py",
    output:
        "docs/results.md",
    log:
        "results/logs/results_page.log",
    benchmark:
        "results/benchmarks/results_page.tsv"
    conda:
        "../envs/roadest.yaml"
    params:
        studies=CHECKED["studies"],
        conditions=CHECKED.get("conditions", {}),
        headline_metric=CFG.headline_metric,
    script:
        "../../scripts/make_results.py"
