# Figures of every run and the study across runs (surfsph.plots, surfsph.study).
#
# Rules: figures (3D runs) / figures_2d (2D runs, same rule with the 2D figure list),
# resolution_study (cases with >= 2 particle spacings), speed_accuracy, summary.
# Targets for `rule all`: study_targets() below.
import re

from surfsph.plots import figure_names

LAB_DIR = "data/dronen2002"
RUN_DIR = "results/{case}/dx{dx}"


def _cases_regex(cases):
    """A wildcard constraint matching exactly these case names (never matches when empty)."""
    return "|".join(re.escape(c) for c in cases) if cases else "(?!x)x"


def _cases_with(predicate):
    return [c for c in config["cases"] if predicate(case_cfg(c))]


CASES_3D = _cases_with(lambda cc: int(cc["dimensions"]) == 3)
CASES_2D = _cases_with(lambda cc: int(cc["dimensions"]) == 2)
CASES_MULTI_DX = _cases_with(lambda cc: len(cc["particle_spacings_m"]) >= 2)


def figure_list(case, dx):
    """The PNG paths of one run: figure_names(dimensions) of the case (plots.FIGURES_3D/_2D)."""
    return [f"results/{case}/dx{dx}/figures/{name}.png"
            for name in figure_names(case_cfg(case)["dimensions"])]


def lab_files(case):
    """The laboratory CSVs present for the case (labdata.available_lab_data): adding one reruns
    the figures and the resolution study."""
    try:
        from surfsph.labdata import available_lab_data
    except ImportError:
        return []
    transect_x = case_cfg(case)["probes"]["transect"]["x_m"]
    return [str(p) for p in available_lab_data(LAB_DIR, case, transect_x).values() if p is not None]


def run_list(cases=None):
    """Every (case, dx) run of the given cases (default RUN_CASES)."""
    return [(c, dx) for c in (cases if cases is not None else RUN_CASES) for dx in dx_list(c)]


def comparison_files(runs):
    """comparison.json of each run when the workflow has a `compare` rule (else none)."""
    if not workflow.is_rule("compare"):
        return []
    return [f"results/{c}/dx{dx}/comparison.json" for c, dx in runs]


def study_targets():
    """Targets of the study stage (figures of every run, resolution studies, chart, summary)."""
    targets = [p for c, dx in run_list() for p in figure_list(c, dx)]
    targets += [f"results/{c}/resolution_study.{ext}" for c in RUN_CASES if c in CASES_MULTI_DX
                for ext in ("png", "json")]
    targets += ["results/study/speed_accuracy.png", "results/study/speed_accuracy.csv",
                "results/study/summary.md"]
    return targets


rule figures:
    """Figures of one 3D run (seed Figs. 5-10): snapshot, mean current, set-up, vorticity,
    transect, profiles.  2D runs use figures_2d (same rule, the 2D figure list)."""
    input:
        means=f"{RUN_DIR}/means.nc",
        findings=f"{RUN_DIR}/findings.json",
        grid=f"{RUN_DIR}/probes/grid.nc",
        lab=lambda wc: lab_files(wc.case),
    output:
        [f"{RUN_DIR}/figures/{name}.png" for name in figure_names(3)],
    wildcard_constraints:
        case=_cases_regex(CASES_3D),
    params:
        config_args=CONFIG_ARGS,
        lab_dir=LAB_DIR,
        out_dir=f"{RUN_DIR}/figures",
        probes_dir=f"{RUN_DIR}/probes",
    log:
        "logs/figures/{case}_dx{dx}.log",
    benchmark:
        "benchmarks/results/figures/{case}_dx{dx}.tsv"
    shell:
        "{SURFSPH} plot {params.config_args} --case {wildcards.case} --dx {wildcards.dx} "
        "--means {input.means} --probes-dir {params.probes_dir} --lab-dir {params.lab_dir} "
        "--output-dir {params.out_dir} > {log} 2>&1"


use rule figures as figures_2d with:
    output:
        [f"{RUN_DIR}/figures/{name}.png" for name in figure_names(2)],
    wildcard_constraints:
        case=_cases_regex(CASES_2D),
    log:
        "logs/figures/{case}_dx{dx}.log",
    benchmark:
        "benchmarks/results/figures/{case}_dx{dx}.tsv"


rule resolution_study:
    """Transects of every particle spacing of a case and the grid-convergence index (three dx)."""
    input:
        means=lambda wc: [f"results/{wc.case}/dx{dx}/means.nc" for dx in dx_list(wc.case)],
        lab=lambda wc: lab_files(wc.case),
    output:
        png="results/{case}/resolution_study.png",
        json="results/{case}/resolution_study.json",
    wildcard_constraints:
        case=_cases_regex(CASES_MULTI_DX),
    params:
        config_args=CONFIG_ARGS,
        lab_dir=LAB_DIR,
        dx_args=lambda wc: " ".join(f"--dx {dx} --means results/{wc.case}/dx{dx}/means.nc"
                                    for dx in dx_list(wc.case)),
    log:
        "logs/study/resolution_study_{case}.log",
    benchmark:
        "benchmarks/results/resolution_study/{case}.tsv"
    shell:
        "{SURFSPH} study resolution {params.config_args} --case {wildcards.case} {params.dx_args} "
        "--lab-dir {params.lab_dir} --output-png {output.png} --output-json {output.json} > {log} 2>&1"


rule speed_accuracy:
    """Cost (core-hours of the simulate rule) against error, one point per run, with its CSV."""
    input:
        means=[f"results/{c}/dx{dx}/means.nc" for c, dx in run_list()],
        benchmarks=[f"benchmarks/results/simulate/{c}_dx{dx}.tsv" for c, dx in run_list()],
        comparisons=comparison_files(run_list()),
    output:
        png="results/study/speed_accuracy.png",
        csv="results/study/speed_accuracy.csv",
    params:
        config_args=CONFIG_ARGS,
        case_args=" ".join(f"--case {c}" for c in RUN_CASES),
    log:
        "logs/study/speed_accuracy.log",
    benchmark:
        "benchmarks/results/study/speed_accuracy.tsv"
    shell:
        "{SURFSPH} study speed-accuracy {params.config_args} {params.case_args} --results-dir results "
        "--benchmarks-dir benchmarks --output-png {output.png} --output-csv {output.csv} > {log} 2>&1"


rule summary:
    """results/study/summary.md: every run's cost, findings, comparison status and figures."""
    input:
        findings=[f"results/{c}/dx{dx}/findings.json" for c, dx in run_list()],
        figures=[p for c, dx in run_list() for p in figure_list(c, dx)],
        resolution=[f"results/{c}/resolution_study.json" for c in RUN_CASES if c in CASES_MULTI_DX],
        speed_png="results/study/speed_accuracy.png",
        speed_csv="results/study/speed_accuracy.csv",
    output:
        "results/study/summary.md",
    params:
        config_args=CONFIG_ARGS,
        case_args=" ".join(f"--case {c}" for c in RUN_CASES),
        resolution_args=lambda wc, input: " ".join(f"--resolution-json {p}" for p in input.resolution),
    log:
        "logs/study/summary.log",
    benchmark:
        "benchmarks/results/study/summary.tsv"
    shell:
        "{SURFSPH} study summary {params.config_args} {params.case_args} --results-dir results "
        "--benchmarks-dir benchmarks {params.resolution_args} --speed-accuracy-png {input.speed_png} "
        "--speed-accuracy-csv {input.speed_csv} --output {output} > {log} 2>&1"
