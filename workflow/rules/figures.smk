FIGURES = (
    ["fig4_observed", "fig5_profiles", "fig_road_psd", "fig_convergence"]
    + [f"fig_errors_{name}" for name in CFG.studies]
    + (["fig_realism"] if "realism" in CFG.studies else [])
)


rule figures:
    """Figures 4 and 5, road PSDs, Monte Carlo convergence, error distributions, and the
    realism study's errors per condition."""
    input:
        **figure_inputs(),
        lib=lib_sources("figures"),
        adapter="scripts/make_figures.py",
    output:
        [
            report(
                f"results/figures/{stem}.png",
                caption=f"../report/{stem}.rst",
                category="Figures",
            )
            for stem in FIGURES
        ],
        [f"results/figures/{stem}.pdf" for stem in FIGURES],
    log:
        "results/logs/figures.log",
    benchmark:
        "results/benchmarks/figures.tsv"
    conda:
        "../envs/roadest.yaml"
    params:
        studies=CHECKED["studies"],
        conditions=CHECKED.get("conditions", {}),
        headline_metric=CFG.headline_metric,
        band=list(CFG.band_cycles_per_m),
        classes=FIGURE_CLASSES,
        estimators=ESTIMATORS,
        margin_m=CFG.margin_m,
    script:
        "../../scripts/make_figures.py"
