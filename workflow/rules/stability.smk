# The stability study (issue 6): `snakemake --cores 2 stability`.  Its own target, not part of
# rule all.  Cheap 2D scenes (tank, dam break, piston flume over a beach) swept around the physics
# defaults; config section `stability:` (workflow/schemas/config.schema.yaml).
from surfsph.stability import output_names

STABILITY_DIR = "results/stability"


rule stability:
    """Sweep C, beta, H/dx, Shepard interval, artificial viscosity, c0 factor and integrator;
    classify every run; write the CSV table, envelope.json/png and the pair heat maps."""
    output:
        [f"{STABILITY_DIR}/{name}" for name in output_names(config["stability"])],
    log:
        "logs/stability/stability.log",
    benchmark:
        "benchmarks/results/stability/stability.tsv"
    threads: min(workflow.cores, config["stability"]["workers"])
    params:
        # Rerun trigger: the sweep's own section and the physics defaults at its centre.
        stage_hash=surfsph_config.config_hash({"stability": config["stability"], "physics": config["physics"]}),
        out_dir=STABILITY_DIR,
    shell:
        "NUMBA_NUM_THREADS=1 {SURFSPH} stability {CONFIG_ARGS} --output-dir {params.out_dir} "
        "--workers {threads} > {log} 2>&1"
