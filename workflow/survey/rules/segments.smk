# Stage segments: one drive's fixed-length segments (IRI, Gd(n0), class, positions, speed).


rule segments:
    input:
        "drives/{drive}/profile.parquet",
    output:
        "drives/{drive}/segments.parquet",
    log:
        "logs/segments/{drive}.log",
    benchmark:
        "benchmarks/segments/{drive}.tsv"
    conda:
        "../../envs/roadest.yaml"
    params:
        segment_m=SURVEY.segment_m,
    script:
        "../scripts/segments.py"
