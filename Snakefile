# sandrepro: reproduction of Zhang, Nadimi & Lewis (Wear 2024) as a build.
# Thin entry point: configuration and rule files only.

configfile: "config/config.yaml"


include: "workflow/rules/common.smk"
include: "workflow/rules/mesh.smk"
include: "workflow/rules/figures.smk"
include: "workflow/rules/simulate.smk"
include: "workflow/rules/analysis.smk"


rule all:
    input:
        all_targets(),
    default_target: True
