"""Rule mesh_case: the particles of one case, placed on the rail (VTU and Abaqus .inp)."""

from sandrepro.geometry.case_layout import case_particle_mesh
from sandrepro.io.atomic import rule_log, write_json
from sandrepro.io.mesh_files import write_mesh

snakemake = snakemake  # noqa: F821  (injected by Snakemake)

with rule_log(snakemake.log[0]):
    config = snakemake.params.config
    mesh = case_particle_mesh(config, snakemake.wildcards.case)
    write_mesh(mesh, snakemake.output.mesh)
    write_mesh(mesh, snakemake.output.inp, material=config["materials"]["particle"],
               cohesive=config["cohesive"])
    summary = {
        "case": snakemake.wildcards.case,
        "n_particles": mesh.n_particles,
        "n_triangles": mesh.n_triangles,
        "n_cohesive": mesh.n_cohesive,
        "n_nodes": mesh.n_nodes,
    }
    write_json(summary, snakemake.output.summary)
    print(summary)
