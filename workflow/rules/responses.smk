rule responses:
    """Clean quarter-car responses of one (road, parameter set, variation, speed) shard."""
    input:
        roads=lambda w: upstream("roads", w),
        lib=responses_sources,
        adapter="scripts/make_responses.py",
    output:
        data("responses"),
    log:
        log("responses"),
    benchmark:
        bench("responses")
    conda:
        "../envs/roadest.yaml"
    params:
        settings=responses_settings,
        roads=roads_settings,
    script:
        "../../scripts/make_responses.py"
