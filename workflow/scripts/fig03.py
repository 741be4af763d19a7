"""Rule figure_03: Fig. 3, the particle meshes with their CPE3 counts."""

from sandrepro.case_meshes import paper_count
from sandrepro.figures import fig03_meshes
from sandrepro.mesh import ParticleSpec
from sandrepro.mesh_io import read_particle_mesh
from sandrepro.workflow_io import rule_log

snakemake = snakemake  # noqa: F821  (injected by Snakemake)

with rule_log(snakemake.log[0]):
    panels = []
    for label, path in zip(snakemake.params.labels, snakemake.input.meshes):
        spec = ParticleSpec(**snakemake.params.specs[label])
        title = label.replace("_", " ")
        panels.append((title, read_particle_mesh(path), paper_count(spec)))
    fig03_meshes.draw(panels, [snakemake.output.png, snakemake.output.pdf])
