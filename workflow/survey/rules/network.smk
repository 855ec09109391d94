# Stage network: with no network in the config, sections built from the drives' own tracks, in
# the config's order of the drives (a drive added last only appends sections), and per drive a
# digest of the sections near its track (network-near.json). A checkpoint: the matches read
# the digests once it has run, and re-match a drive only when its digest changed.


checkpoint network:
    input:
        expand("drives/{drive}/profile.parquet", drive=DRIVES),
    output:
        "network.gpkg",
        "network-near.json",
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
