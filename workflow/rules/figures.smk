# Paper-style figures; each is a named target (snakemake --cores 2 fig03).


rule figure_03:
    input:
        meshes=expand("results/meshes/particles/{particle}.vtu", particle=PARTICLES),
    output:
        png=report("results/figures/fig03.png", caption="../report/fig03.rst", category="Meshes"),
        pdf="results/figures/fig03.pdf",
    params:
        labels=PARTICLES,
        specs=lambda wc: {k: vars(v) for k, v in configured_particles(config).items()},
    log:
        "logs/figures/fig03.log",
    message:
        "Drawing Fig. 3 (particle meshes)"
    script:
        "../scripts/fig03.py"


rule fig03:
    input:
        rules.figure_03.output,
