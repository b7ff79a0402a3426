# Default Snakemake profile (picked up automatically from profiles/default/).
# Keys are Snakemake command-line flags without the leading dashes.
cores: 2
printshellcmds: true
show-failed-logs: true
# A job killed half-way leaves no declared output behind (every output is written atomically and
# the simulate rule keeps its checkpoints in results/{case}/dx{dx}/run/, outside its declared output
# complete.json), so Snakemake may delete incomplete outputs and rerun: no keep-incomplete needed.
rerun-incomplete: true
