# Analysis of one run: wave averages (means.nc), the seed's findings, the laboratory comparison.
#
# Rules: average (probe netCDF -> means.nc), findings (means.nc -> findings.json),
# compare (means.nc + data/dronen2002 CSVs present -> comparison.json).  The probe files come from
# extract_probes_<case> (probes.smk: probe_outputs_wc).  Rerun trigger of all three: the hash of the
# sections that decide the averages (config.stage_hash(..., "average", dx)), not the config list.

from surfsph.labdata import lab_csv_paths

ANALYSIS_LAB_DIR = "data/dronen2002"


rule average:
    """Wave-averaged fields of a run over every averaging window (DESIGN.md, Means)."""
    input:
        probes=probe_outputs_wc,
    output:
        means="results/{case}/dx{dx}/means.nc",
    log:
        "logs/average/{case}_dx{dx}.log",
    benchmark:
        "benchmarks/results/average/{case}_dx{dx}.tsv"
    params:
        stage_hash=lambda wc: surfsph_config.stage_hash(case_cfg(wc.case), "average", float(wc.dx)),
        probes_dir=lambda wc, input: os.path.dirname(input.probes[0]),
    shell:
        "{SURFSPH} average {CONFIG_ARGS} --case {wildcards.case} --dx {wildcards.dx} "
        "--probes-dir {params.probes_dir} --output {output.means} > {log} 2>&1"


rule findings:
    """The seed's qualitative findings checked at the primary window (DESIGN.md, Findings)."""
    input:
        means="results/{case}/dx{dx}/means.nc",
    output:
        findings="results/{case}/dx{dx}/findings.json",
    log:
        "logs/findings/{case}_dx{dx}.log",
    benchmark:
        "benchmarks/results/findings/{case}_dx{dx}.tsv"
    params:
        stage_hash=lambda wc: surfsph_config.stage_hash(case_cfg(wc.case), "average", float(wc.dx)),
    shell:
        "{SURFSPH} findings {CONFIG_ARGS} --case {wildcards.case} --dx {wildcards.dx} "
        "--means {input.means} --output {output.findings} > {log} 2>&1"


rule compare:
    """RMSE, bias, Willmott d and Pearson r against the laboratory CSVs present (labdata.py)."""
    input:
        means="results/{case}/dx{dx}/means.nc",
        # adding or editing a laboratory CSV reruns the comparison
        lab=lambda wc: lab_csv_paths(ANALYSIS_LAB_DIR, case_cfg(wc.case)),
    output:
        comparison="results/{case}/dx{dx}/comparison.json",
    log:
        "logs/compare/{case}_dx{dx}.log",
    benchmark:
        "benchmarks/results/compare/{case}_dx{dx}.tsv"
    params:
        stage_hash=lambda wc: surfsph_config.stage_hash(case_cfg(wc.case), "average", float(wc.dx)),
        data_dir=ANALYSIS_LAB_DIR,
    shell:
        "{SURFSPH} compare {CONFIG_ARGS} --case {wildcards.case} --dx {wildcards.dx} "
        "--means {input.means} --data-dir {params.data_dir} --output {output.comparison} > {log} 2>&1"
