TABLE_NUMBERS = list(range(3, 9)) + ([9] if "realism" in CFG.studies else [])


rule tables:
    """The paper's Tables 3 to 8 and the realism study's Table 9 (CSV, Markdown, LaTeX) from
    every sample's errors."""
    input:
        errors="results/tables/errors.parquet",
        lib=lib_sources("tables"),
        adapter="scripts/make_tables.py",
    output:
        [
            report(
                f"results/tables/table{n}.csv",
                caption=f"../report/table{n}.rst",
                category="Tables",
            )
            for n in TABLE_NUMBERS
        ],
        [
            f"results/tables/table{n}.{ext}"
            for n in TABLE_NUMBERS
            for ext in ("md", "tex")
        ],
    log:
        "results/logs/tables.log",
    benchmark:
        "results/benchmarks/tables.tsv"
    conda:
        "../envs/roadest.yaml"
    params:
        studies=CHECKED["studies"],
        conditions=CHECKED.get("conditions", {}),
        headline_metric=CFG.headline_metric,
        band=list(CFG.band_cycles_per_m),
    script:
        "../../scripts/make_tables.py"
