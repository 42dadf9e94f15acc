# Snakemake profile for a workstation: `seamap run --profile local` (the default).
rerun-triggers: [mtime, params, input, software-env, code]
rerun-incomplete: true
keep-going: false
printshellcmds: false
