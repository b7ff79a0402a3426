# Fixed Eulerian probes: the run's raw segments (run/layout.npz, run/probes/seg_*.npz) to CF netCDF.
#
# The set of probe files depends on the case (2D: grid.nc, gauges.nc; 3D adds transect_x{x}.nc and
# profiles.nc, the transect's name from probes.transect.x_m), and Snakemake outputs cannot be
# functions, so there is one rule per configured case, named extract_probes_<case>; the resolution
# stays a wildcard.  `snakemake --until extract_probes_test3`, `-R extract_probes_test3`.
# Downstream rules take probe_outputs(case, dx) (or the lambda probe_outputs_wc) as input.

from surfsph.probes import probe_file_names


def probe_outputs(case, dx):
    """The netCDF files `surfsph extract` writes for a case at resolution dx ('0.04')."""
    return [f"results/{case}/dx{dx}/probes/{name}" for name in probe_file_names(case_cfg(case))]


def probe_outputs_wc(wildcards):
    """probe_outputs for a job with {case} and {dx} wildcards (input function)."""
    return probe_outputs(wildcards.case, wildcards.dx)


for _case in config["cases"]:

    rule:
        name:
            f"extract_probes_{_case}"
        input:
            run=f"results/{_case}/dx{{dx}}/run/complete.json",
        output:
            [f"results/{_case}/dx{{dx}}/probes/{name}" for name in probe_file_names(case_cfg(_case))],
        log:
            f"logs/extract_probes/{_case}_dx{{dx}}.log",
        benchmark:
            f"benchmarks/results/extract_probes/{_case}_dx{{dx}}.tsv"
        params:
            case=_case,
            # Rerun trigger: what decides the extraction's result (not the config file list).
            stage_hash=lambda wc, case=_case: surfsph_config.stage_hash(
                case_cfg(case), "extract", float(wc.dx)
            ),
            run_dir=lambda wc, input: os.path.dirname(input.run),
            output_dir=lambda wc, output: os.path.dirname(output[0]),
        shell:
            "{SURFSPH} extract {CONFIG_ARGS} --case {params.case} --dx {wildcards.dx} "
            "--run-dir {params.run_dir} --output-dir {params.output_dir} > {log} 2>&1"
