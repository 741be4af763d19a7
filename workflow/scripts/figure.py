"""Rules figure_NN: one paper figure, chosen by ``params.figure``.

Inputs by figure: ``dataset`` (Figs. 5-8, 11), ``traction`` and ``braking`` run files
(Fig. 4), ``run`` (Fig. 10), ``runs`` (Fig. 12), ``mesh`` (Fig. 1, a case's particle VTU);
Figs. 1 and 2 take config blocks through ``params``.
"""

from pathlib import Path

from sandrepro.analysis.datasets import read_case, read_dataset
from sandrepro.io.atomic import rule_log

snakemake = snakemake  # noqa: F821  (injected by Snakemake)

with rule_log(snakemake.log[0]):
    name = snakemake.params.figure
    outputs = [snakemake.output.png, snakemake.output.pdf]
    inp = snakemake.input
    if name == "fig01":
        from sandrepro.figures import fig01_model
        from sandrepro.geometry.case_layout import rail_mesh
        from sandrepro.io.mesh_files import read_particle_mesh

        config = snakemake.params.config
        fig01_model.draw(config, read_particle_mesh(inp.mesh), outputs,
                         rail_mesh=rail_mesh(config))
    elif name == "fig02":
        from sandrepro.figures import fig02_cohesive_law

        fig02_cohesive_law.draw(snakemake.params.cohesive, outputs)
    elif name == "fig04":
        from sandrepro.figures import fig04_fracture

        fig04_fracture.draw(read_case(inp.traction), read_case(inp.braking), outputs,
                            wheel_radius=snakemake.params.wheel_radius)
    elif name == "fig10":
        from sandrepro.figures import fig10_case2_braking

        fig10_case2_braking.draw(read_case(inp.run), outputs,
                                 wheel_radius=snakemake.params.wheel_radius)
    elif name == "fig12":
        from sandrepro.figures import fig12_fragments

        fig12_fragments.draw([(Path(p).stem, read_case(p)) for p in inp.runs], outputs)
    else:
        from importlib import import_module

        modules = {"fig05": "fig05_size_traction", "fig06": "fig06_size_braking",
                   "fig07": "fig07_shape_traction", "fig08": "fig08_shape_braking",
                   "fig11": "fig11_number"}
        module = import_module(f"sandrepro.figures.{modules[name]}")
        module.draw(read_dataset(inp.dataset), outputs)
    print(f"{name}: wrote {', '.join(map(str, outputs))}")
