rule estimates:
    """One estimator on one shard of a cell, scored in the same job: the errors shard (every
    metric, IRI and ISO class per sample), the flags and diagnostics of every sample, and the
    first sample's estimated road (examples, for the figures). An estimator that reuses
    another's fits (ica_oracle: ica's FastICA fits) reads them from that one's estimates.
    """
    input:
        observed=observed,
        responses=data("responses"),
        truth=data("truth"),
        fits=reused_fits,
        lib=lib_sources("estimates"),
        adapter="scripts/make_estimates.py",
    output:
        errors=data("errors"),
        estimates=data("estimates"),
        example=data("examples"),
    log:
        log("estimates"),
    benchmark:
        bench("estimates")
    conda:
        "../envs/roadest.yaml"
    params:
        settings=estimates_settings,
        fits=fit_settings,
        errors=errors_settings,
        noisy=noisy_settings,
        responses=responses_settings,
        truth=truth_settings,
    script:
        "../../scripts/make_estimates.py"
