rule bathymetry:
    """The case's bed (CF netCDF) and its plan-view and cross-section figure."""
    output:
        nc="results/{case}/bathymetry.nc",
        png="results/{case}/figures/bathymetry.png",
    log:
        "logs/bathymetry/{case}.log",
    benchmark:
        "benchmarks/results/bathymetry/{case}.tsv"
    params:
        # The geometry's hash: a geometry change reruns this rule (params rerun trigger).  The config
        # file list ({CONFIG_ARGS}, a global from common.smk) is deliberately NOT a param: adding an
        # overlay that leaves the geometry unchanged must not rerun the stage.
        stage_hash=lambda wc: surfsph_config.stage_hash(case_cfg(wc.case), "bathymetry"),
    shell:
        "{SURFSPH} bathymetry {CONFIG_ARGS} --case {wildcards.case} "
        "--output {output.nc} --figure {output.png} > {log} 2>&1"
