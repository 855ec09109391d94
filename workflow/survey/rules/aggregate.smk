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
    conda:
        "../../envs/roadest.yaml"
    params:
        min_coverage=SURVEY.min_coverage,
    script:
        "../scripts/aggregate.py"
