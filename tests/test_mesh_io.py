"""Mesh files: Abaqus .inp with CPE3/COH2D4 and VTU read back with the same elements."""

import numpy as np
import pytest
from robustness_helpers import CASE, write_tiny_config

from sandrepro import config as cfg
from sandrepro import wheel_rail
from sandrepro.geometry.case_layout import case_particle_mesh, rail_mesh
from sandrepro.io.mesh_files import read_abaqus, read_particle_mesh, read_rail_mesh, write_mesh


@pytest.fixture(scope="module")
def case2(paper_config):
    return case_particle_mesh(paper_config, "number_case2_braking")


def test_abaqus_inp_reads_back_with_same_element_counts(case2, tmp_path, paper_config):
    path = tmp_path / "case2.inp"
    write_mesh(
        case2,
        path,
        material=paper_config["materials"]["particle"],
        cohesive=paper_config["cohesive"],
    )
    text = path.read_text()
    assert "TYPE=CPE3" in text and "TYPE=COH2D4" in text and "*COHESIVE SECTION" in text
    m = read_abaqus(path)
    counts = {c.type: len(c.data) for c in m.cells}
    assert counts == {"triangle": case2.n_triangles, "quad": case2.n_cohesive}
    back = read_particle_mesh(path)
    np.testing.assert_array_equal(back.cohesive, case2.cohesive)
    np.testing.assert_allclose(back.nodes, case2.nodes, rtol=0, atol=1e-12)


@pytest.mark.parametrize("suffix", [".vtu"])
def test_paraview_file_round_trips_particle_mesh(case2, tmp_path, suffix):
    path = tmp_path / f"case2{suffix}"
    write_mesh(case2, path)
    back = read_particle_mesh(path)
    assert (back.n_triangles, back.n_cohesive, back.n_particles) == (
        case2.n_triangles,
        case2.n_cohesive,
        4,
    )
    assert back.boundary_edges.shape == case2.boundary_edges.shape
    np.testing.assert_array_equal(back.cohesive_triangles, case2.cohesive_triangles)


def test_rail_writes_as_vtu(paper_config, tmp_path):
    import meshio

    rail = rail_mesh(paper_config)
    write_mesh(rail, tmp_path / "rail.vtu")
    m = meshio.read(tmp_path / "rail.vtu")
    assert len(m.cells[0].data) == rail.n_triangles
    with pytest.raises(ValueError, match="particle meshes"):
        write_mesh(rail, tmp_path / "rail.inp")


def test_malformed_mesh_file_gives_clear_error(tmp_path):
    bad = tmp_path / "bad.vtu"
    bad.write_text("this is not a mesh")
    with pytest.raises(ValueError, match="not a readable mesh file"):
        read_particle_mesh(bad)


def test_rail_vtu_reads_back_as_the_same_rail(tmp_path, paper_config):
    rail = rail_mesh(paper_config)
    write_mesh(rail, tmp_path / "rail.vtu")
    back = read_rail_mesh(tmp_path / "rail.vtu", paper_config["rail"]["depth"])
    for name in ("nodes", "triangles", "top_nodes", "bottom_nodes", "top_edges"):
        a, b = getattr(rail, name), getattr(back, name)
        assert a.dtype == b.dtype and np.array_equal(a, b), name


def test_a_run_built_from_the_mesh_files_is_the_run_meshed_from_the_config(tmp_path, root):
    """The workflow's runs read the mesh rules' files: the model must be the same, bit for bit."""
    config = cfg.load(write_tiny_config(root, tmp_path / "tiny.yaml"))
    meshed = wheel_rail.build(config, CASE)
    write_mesh(case_particle_mesh(config, CASE), tmp_path / "case.vtu")
    write_mesh(rail_mesh(config), tmp_path / "rail.vtu")
    read = wheel_rail.build(config, CASE,
                            particle_mesh=read_particle_mesh(tmp_path / "case.vtu"),
                            rail=read_rail_mesh(tmp_path / "rail.vtu", config["rail"]["depth"]))
    assert read.solver.dt == meshed.solver.dt
    for name in ("nodes", "triangles", "material_id"):
        assert np.array_equal(getattr(read.solver.model, name), getattr(meshed.solver.model, name))
    assert np.array_equal(read.solver.mass, meshed.solver.mass)
    for name, value in meshed.cd._asdict().items():
        assert np.array_equal(np.asarray(getattr(read.cd, name)), np.asarray(value)), name
