"""netCDF histories and snapshots (units on every variable, atomic writes) and VTU files."""

import os

import meshio
import numpy as np
import pytest
import xarray as xr

from sandrepro.geometry.cohesive_insertion import insert_cohesive
from sandrepro.geometry.particles import mesh_ellipse
from sandrepro.solver.history import snapshots_dataset, write_netcdf, write_vtu
from sandrepro.solver.model import Model, RigidPlane
from sandrepro.solver.solver import Solver


@pytest.fixture(scope="module")
def run():
    mesh = insert_cohesive(*mesh_ellipse(1.0, 1.0, 0.2))
    v0 = np.zeros_like(mesh.nodes)
    v0[:, 0] = np.where(mesh.nodes[:, 0] > 0, 1.0, -1.0) * 20000.0
    be = np.unique(mesh.boundary_edges)
    plane = RigidPlane(np.array([0.0, -0.5]), np.array([0.0, 1.0]), be, 1e4)
    model = Model.from_mesh(mesh, initial_velocity=v0, planes=[plane])
    solver = Solver(model)
    st = solver.initial_state()
    snaps = []
    hist = solver.run(st, 400, 40, snapshot_every=200, snapshots=snaps)
    return solver, st, hist, snaps


def _all_have_units(ds):
    for name in list(ds.data_vars) + list(ds.coords):
        attrs = ds[name].attrs
        assert "units" in attrs and "long_name" in attrs, name


def test_netcdf_history_has_units(run, tmp_path):
    solver, st, hist, _ = run
    path = write_netcdf(hist.to_dataset(attrs={"case": "test"}), tmp_path / "history.nc")
    with xr.open_dataset(path) as ds:
        _all_have_units(ds)
        assert ds["time"].attrs["units"] == "s"
        assert ds["kinetic"].attrs["units"] == "mJ"
        assert ds["platen_force"].attrs["units"] == "N"
        assert ds.sizes["time"] == 11
        np.testing.assert_allclose(ds["strain"].values, hist["strain"])
        assert ds.attrs["case"] == "test"
        assert ds["n_deleted"].values[-1] == st.acc[7]


def test_netcdf_snapshots_have_units_and_model_order(run, tmp_path):
    solver, st, _, snaps = run
    assert len(snaps) == 3  # t = 0, step 200, step 400
    ds_mem = snapshots_dataset(snaps, solver)
    path = write_netcdf(ds_mem, tmp_path / "snap.nc")
    with xr.open_dataset(path) as ds:
        _all_have_units(ds)
        assert ds["position"].shape == (3, solver.model.n_nodes, 2)
        assert ds["deleted"].dtype == np.int8
        np.testing.assert_array_equal(ds["position"].values[-1], st.x)
        # damage and deleted flags are in the model's cohesive order
        np.testing.assert_array_equal(ds["deleted"].values[-1],
                                      solver.cohesive_in_model_order(st.deleted))
        np.testing.assert_array_equal(ds["cohesive_nodes"].values, solver.model.cohesive)


def test_netcdf_write_is_atomic(run, tmp_path, monkeypatch):
    """A failed write leaves the old file intact and no temporary file behind."""
    _, _, hist, _ = run
    path = tmp_path / "h.nc"
    write_netcdf(hist.to_dataset(), path)
    before = path.read_bytes()

    def boom(self, *a, **k):
        with open(a[0], "wb") as fh:
            fh.write(b"partial")
        raise RuntimeError("disk full")

    monkeypatch.setattr(xr.Dataset, "to_netcdf", boom)
    with pytest.raises(RuntimeError):
        write_netcdf(hist.to_dataset(), path)
    assert path.read_bytes() == before
    assert os.listdir(tmp_path) == ["h.nc"]


def test_vtu_snapshot_has_damage_and_displacement(run, tmp_path):
    solver, st, _, snaps = run
    path = write_vtu(tmp_path / "s.vtu", solver.model, snaps[-1])
    mesh = meshio.read(path)
    assert mesh.cells[0].type == "triangle"
    assert mesh.cells[0].data.shape[0] == solver.model.n_triangles
    u = mesh.point_data["displacement"][:, :2]
    np.testing.assert_allclose(u, st.x - solver.model.nodes, rtol=1e-12, atol=1e-15)
    dmg = mesh.cell_data["damage"][0]
    assert dmg.shape == (solver.model.n_triangles,)
    assert 0.0 <= dmg.min() and dmg.max() <= 1.0
    assert dmg.max() > 0.5  # the disc was torn
    assert "stress_xx" in mesh.cell_data and "deleted_edges" in mesh.cell_data
