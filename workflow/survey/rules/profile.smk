# Stage profile: one drive's estimated profile with positions (the car's calibration, if any).


rule profile:
    input:
        unpack(profile_inputs),
    output:
        "drives/{drive}/profile.parquet",
    log:
        "logs/profile/{drive}.log",
    benchmark:
        "benchmarks/profile/{drive}.tsv"
    conda:
        "../../envs/roadest.yaml"
    params:
        car=lambda wildcards: SURVEY.drive(wildcards.drive).car,
        calibration=lambda wildcards: SURVEY.drive(wildcards.drive).calibration,
    script:
        "../scripts/profile.py"
