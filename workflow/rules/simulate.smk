# The SPH run of a case at one resolution.  The run directory holds the probe layout, the raw
# probe segments, the checkpoint and the diagnostics; only run/complete.json is a declared output,
# so Snakemake's cleanup of an interrupted job never removes the checkpoint: rerunning the job
# (the default profile has rerun-incomplete) resumes from it with no lost or duplicated samples.


rule simulate:
    """Run the case's SPH scene to run.duration_s, sampling the fixed Eulerian probes."""
    input:
        bathymetry="results/{case}/bathymetry.nc",
    output:
        complete="results/{case}/dx{dx}/run/complete.json",
    log:
        "logs/simulate/{case}_dx{dx}.log",
    benchmark:
        "benchmarks/results/simulate/{case}_dx{dx}.tsv"
    threads: 2  # this machine; on more cores: --set-threads simulate=N (profiles/slurm sets 8)
    params:
        # Rerun trigger: what decides the run's result (not the list of config files).
        stage_hash=lambda wc: surfsph_config.stage_hash(case_cfg(wc.case), "simulate", float(wc.dx)),
        run_dir=lambda wc, output: os.path.dirname(output.complete),
    shell:
        # Numba's thread count follows Snakemake's {threads} (Snakemake sets OMP_NUM_THREADS only);
        # the log is appended to, so a resumed run keeps the history of its earlier attempts.
        "NUMBA_NUM_THREADS={threads} {SURFSPH} simulate {CONFIG_ARGS} --case {wildcards.case} "
        "--dx {wildcards.dx} --run-dir {params.run_dir} --threads {threads} >> {log} 2>&1"
