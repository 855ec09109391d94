rule estimates:
    """Every estimator on one shard of a cell, scored against the true road: per estimator,
    every sample's estimated road (float32) with its flags and diagnostics, the first
    sample's alone (examples, for the figures) and the errors (every metric, IRI and ISO
    class per sample). The outputs are updated in place: an estimator whose estimates
    already carry its current settings and code digest is not run again (editing one
    estimator's source recomputes that estimator only), and one whose errors carry the
    current scoring's digest is not scored again (editing the metrics re-scores the stored
    estimates, and estimates nothing)."""
    input:
        observed=observed,
        truth=lambda w: upstream("truth", w),
        responses=lambda w: upstream("responses", w),
        lib=lib_sources("estimates"),
        adapter="scripts/make_estimates.py",
    output:
        estimates=per_estimator("estimates"),
        examples=per_estimator("examples"),
        errors=per_estimator("errors"),
    log:
        log("estimates"),
    benchmark:
        bench("estimates")
    conda:
        "../envs/roadest.yaml"
    params:
        estimators=RUN_ESTIMATORS,
        settings=lambda w: {e: estimates_settings(w, e) for e in RUN_ESTIMATORS},
        scoring=lambda w: {e: errors_settings(w, e) for e in RUN_ESTIMATORS},
        observed=observed_settings,
        clean=lambda w: settings.observes_responses(CFG, w.cond, w.snr),
        responses=responses_settings,
        truth=truth_settings,
    script:
        "../../scripts/make_estimates.py"


rule estimates_extra:
    """One estimator that a study adds for some of its cells (``extra_estimators``) on one
    shard of such a cell, estimated and scored as rule estimates does for the config's
    estimators (the same adapter, outputs and caching)."""
    input:
        observed=observed,
        truth=lambda w: upstream("truth", w),
        responses=lambda w: upstream("responses", w),
        lib=lib_sources("estimates_extra"),
        adapter="scripts/make_estimates.py",
    output:
        estimates=[update(data("estimates"))],
        examples=[update(data("examples"))],
        errors=[update(data("errors"))],
    log:
        f"results/logs/estimates_extra/{PATHS['estimates']}.log",
    benchmark:
        f"results/benchmarks/estimates_extra/{PATHS['estimates']}.tsv"
    wildcard_constraints:
        estimator=_alternatives(EXTRA_ESTIMATORS) if EXTRA_ESTIMATORS else "(?!)",
    conda:
        "../envs/roadest.yaml"
    params:
        estimators=lambda w: [w.estimator],
        settings=lambda w: {w.estimator: estimates_settings(w, w.estimator)},
        scoring=lambda w: {w.estimator: errors_settings(w, w.estimator)},
        observed=observed_settings,
        clean=lambda w: settings.observes_responses(CFG, w.cond, w.snr),
        responses=responses_settings,
        truth=truth_settings,
    script:
        "../../scripts/make_estimates.py"
