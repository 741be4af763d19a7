"""Rule mesh_rail: the graded rail mesh."""

from sandrepro.geometry.case_layout import rail_mesh
from sandrepro.io.atomic import rule_log, write_json
from sandrepro.io.mesh_files import write_mesh

snakemake = snakemake  # noqa: F821  (injected by Snakemake)

with rule_log(snakemake.log[0]):
    config = {"rail": snakemake.params.rail, "mesh": snakemake.params.mesh}
    rail = rail_mesh(config)
    write_mesh(rail, snakemake.output.mesh)
    lengths = rail.edge_lengths()
    summary = {
        "n_triangles": rail.n_triangles,
        "n_nodes": rail.n_nodes,
        "smallest_edge_mm": float(lengths.min()),
        "largest_edge_mm": float(lengths.max()),
        "n_top_nodes": int(rail.top_nodes.size),
    }
    write_json(summary, snakemake.output.summary)
    print(summary)
