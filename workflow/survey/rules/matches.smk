# Stage matches: one drive's passes over the sections, per direction of travel. On a network
# given in the config it reruns when the file changes; on one built from the tracks, when the
# sections near the drive's track change (their digest, a param), not on every rebuild.


rule matches:
    input:
        unpack(matches_inputs),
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
        near_sections=near_digest,
    script:
        "../scripts/matches.py"
