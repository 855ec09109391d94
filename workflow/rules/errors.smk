rule errors_table:
    """Every sample's metrics of the study in one tidy table."""
    input:
        shards=all_errors(),
        lib=lib_sources("errors_table"),
        adapter="scripts/make_errors_table.py",
    output:
        "results/tables/errors.parquet",
    log:
        "results/logs/errors_table.log",
    benchmark:
        "results/benchmarks/errors_table.tsv"
    conda:
        "../envs/roadest.yaml"
    params:
        expect=all_errors_keys(),
    script:
        "../../scripts/make_errors_table.py"
