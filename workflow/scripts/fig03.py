"""Rule figure_03: Fig. 3, the particle meshes with their CPE3 counts."""

from sandrepro.figures import fig03_meshes
from sandrepro.geometry.case_layout import paper_count
from sandrepro.geometry.particles import ParticleSpec
from sandrepro.io.atomic import rule_log
from sandrepro.io.mesh_files import read_particle_mesh

snakemake = snakemake  # noqa: F821  (injected by Snakemake)

with rule_log(snakemake.log[0]):
    panels = []
    for label, path in zip(snakemake.params.labels, snakemake.input.meshes):
        spec = ParticleSpec(**snakemake.params.specs[label])
        title = label.replace("_", " ")
        panels.append((title, read_particle_mesh(path), paper_count(spec)))
    fig03_meshes.draw(panels, [snakemake.output.png, snakemake.output.pdf])
