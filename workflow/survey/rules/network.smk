# Stage network: with no network in the config, sections built from the drives' own tracks.


rule network:
    input:
        expand("drives/{drive}/profile.parquet", drive=DRIVES),
    output:
        "network.gpkg",
    log:
        "logs/network.log",
    benchmark:
        "benchmarks/network.tsv"
    conda:
        "../../envs/roadest.yaml"
    params:
        section_m=SURVEY.section_m,
        tolerance_m=SURVEY.tolerance_m,
    script:
        "../scripts/network.py"
