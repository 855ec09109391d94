# Stage aggregate: the network table per section and direction, and its maps.


rule aggregate:
    input:
        network=NETWORK,
        matches=expand("drives/{drive}/matches.parquet", drive=DRIVES),
    output:
        multiext("sections", ".csv", ".geojson", ".gpkg", ".html", ".png", ".json"),
    log:
        "logs/aggregate.log",
    benchmark:
        "benchmarks/aggregate.tsv"
    params:
        min_coverage=SURVEY.min_coverage,
    conda:
        "../../envs/roadest.yaml"
    script:
        "../scripts/aggregate.py"
