# surfsph: SPH rip-current study of the Droenen (2002) bar / rip-channel experiment.
# Full study:  snakemake --cores 2          First look:  snakemake --cores 2 --configfile config/quick.yaml
from snakemake.utils import min_version, validate

min_version("9.0")


configfile: "config/config.yaml"


validate(config, "workflow/schemas/config.schema.yaml")


include: "workflow/rules/common.smk"
include: "workflow/rules/bathymetry.smk"
include: "workflow/rules/simulate.smk"
include: "workflow/rules/probes.smk"
include: "workflow/rules/analysis.smk"
include: "workflow/rules/study.smk"
include: "workflow/rules/stability.smk"


rule all:
    default_target: True
    input:
        all_targets(),
        study_targets(),
