rule errors:
    """Every estimator's estimates of one shard of a cell scored against the true road: per
    estimator, the errors shard (every metric, IRI and ISO class per sample). Updated in
    place as rule estimates is: an estimator whose errors already carry their current
    settings (the estimates' and the scoring code's digests) is not scored again."""
    input:
        estimates=lambda w: [
            data("estimates").format(**keys(w), estimator=e) for e in RUN_ESTIMATORS
        ],
        truth=lambda w: upstream("truth", w),
        responses=lambda w: upstream("responses", w),
        lib=lib_sources("errors"),
        adapter="scripts/make_errors.py",
    output:
        errors=per_estimator("errors"),
    log:
        log("errors"),
    benchmark:
        bench("errors")
    conda:
        "../envs/roadest.yaml"
    params:
        estimators=RUN_ESTIMATORS,
        settings=lambda w: {e: errors_settings(w, e) for e in RUN_ESTIMATORS},
        estimates=lambda w: {e: estimates_settings(w, e) for e in RUN_ESTIMATORS},
        truth=truth_settings,
        responses=responses_settings,
    script:
        "../../scripts/make_errors.py"


rule errors_extra:
    """The errors of one estimator that a study adds for some of its cells, on one shard of
    such a cell, as rule errors does for the config's estimators."""
    input:
        estimates=[data("estimates")],
        truth=lambda w: upstream("truth", w),
        responses=lambda w: upstream("responses", w),
        lib=lib_sources("errors"),
        adapter="scripts/make_errors.py",
    output:
        errors=[update(data("errors"))],
    log:
        f"results/logs/errors_extra/{PATHS['errors']}.log",
    benchmark:
        f"results/benchmarks/errors_extra/{PATHS['errors']}.tsv"
    wildcard_constraints:
        estimator=_alternatives(EXTRA_ESTIMATORS) if EXTRA_ESTIMATORS else "(?!)",
    conda:
        "../envs/roadest.yaml"
    params:
        estimators=lambda w: [w.estimator],
        settings=lambda w: {w.estimator: errors_settings(w, w.estimator)},
        estimates=lambda w: {w.estimator: estimates_settings(w, w.estimator)},
        truth=truth_settings,
        responses=responses_settings,
    script:
        "../../scripts/make_errors.py"
