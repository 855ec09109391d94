# Stage matches: one drive's passes over the sections, per direction of travel.


rule matches:
    input:
        profile="drives/{drive}/profile.parquet",
        network=NETWORK,
    output:
        "drives/{drive}/matches.parquet",
    log:
        "logs/matches/{drive}.log",
    benchmark:
        "benchmarks/matches/{drive}.tsv"
    conda:
        "../../envs/roadest.yaml"
    params:
        tolerance_m=SURVEY.tolerance_m,
    script:
        "../scripts/matches.py"
