"""What an explicit run records: time histories and snapshots (netCDF), VTU files.

Every netCDF variable carries ``attrs["units"]`` and ``attrs["long_name"]``. netCDF
files are written atomically: to a temporary name in the target directory, then
``os.replace``, so a reader (or an interrupted workflow) never sees half a file.

Units: mm, N, MPa, t, s; energies mJ (N mm).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sandrepro.io.atomic import atomic_path
from sandrepro.solver.state import ACC_N_DELETED

#: units and long names of the history variables
HISTORY_VARIABLES = {
    "step": ("1", "time step count"),
    "kinetic": ("mJ", "kinetic energy at the whole step, sum m |v^n|^2 / 2"),
    "kinetic_cd": ("mJ", "central-difference kinetic energy, sum m v^(n-1/2) . v^(n+1/2) / 2"),
    "strain": ("mJ", "bulk elastic strain energy"),
    "cohesive": ("mJ", "recoverable energy of the cohesive elements"),
    "contact": ("mJ", "penalty energy of the rigid platens"),
    "fracture": ("mJ", "fracture energy dissipated by the cohesive elements"),
    "viscous": ("mJ", "energy dissipated by bulk viscosity"),
    "external_work": ("mJ", "work of external forces, reactions and platens"),
    "total": ("mJ", "kinetic_cd + strain + cohesive + contact + fracture + viscous"
                    " - external work"),
    "balance_error": ("1", "|total - total(0)| / max(kinetic, strain, |work|, |total(0)|)"),
    "n_deleted": ("1", "number of deleted cohesive elements"),
    "reaction": ("N", "sum of the reactions of the prescribed-velocity dofs"),
    "platen_force": ("N", "force of each rigid platen on the body"),
    "platen_displacement": ("mm", "displacement of each rigid platen"),
}


class History:
    """Time history recorded at output intervals (see :meth:`Solver.run`).

    ``extra`` variables returned by a callback are stored too; give their units
    with :meth:`set_units` (default ``"1"``).
    """

    def __init__(self):
        self.time: list[float] = []
        self.data: dict[str, list] = {}
        self.units: dict[str, tuple[str, str]] = dict(HISTORY_VARIABLES)

    def __len__(self) -> int:
        return len(self.time)

    def set_units(self, name: str, units: str, long_name: str) -> None:
        self.units[name] = (units, long_name)

    def _add(self, name, value):
        self.data.setdefault(name, []).append(np.asarray(value, dtype=np.float64).copy())

    def record(self, solver, st, extra: dict | None = None) -> None:
        """Append the energies, reactions and platen forces of ``st``."""
        self.time.append(st.time)
        self._add("step", st.step)
        for k, val in solver.energies(st).items():
            self._add(k, val)
        self._add("n_deleted", st.acc[ACC_N_DELETED])
        r = np.zeros(2)
        pd = solver.bc.pres_dofs
        if pd.size:
            np.add.at(r, pd % 2, st.reaction)
        self._add("reaction", r)
        self._add("platen_force", st.plane_force)
        self._add("platen_displacement", st.plane_disp)
        for k, val in (extra or {}).items():
            self._add(k, val)

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "time":
            return np.asarray(self.time)
        return np.stack(self.data[name])

    def to_dataset(self, attrs: dict | None = None):
        """xarray Dataset with dimension ``time`` (s)."""
        import xarray as xr

        t = np.asarray(self.time)
        ds = xr.Dataset(coords={"time": ("time", t, {"units": "s", "long_name": "time"})})
        for name, vals in self.data.items():
            arr = np.stack(vals)
            units, long_name = self.units.get(name, ("1", name))
            dims = ("time",)
            if arr.ndim == 2:
                dims = ("time", "component") if arr.shape[1] == 2 and name == "reaction" \
                    else ("time", f"{name}_dim1")
            elif arr.ndim == 3:
                dims = ("time", "platen", "component")
            ds[name] = (dims, arr, {"units": units, "long_name": long_name})
        if "component" in ds.dims:
            ds = ds.assign_coords(component=("component", ["x", "y"][: ds.sizes["component"]],
                                             {"units": "1", "long_name": "vector component"}))
        ds.attrs.update({"title": "sandrepro explicit time history",
                         "units_system": "mm, N, MPa, t, s; energy mJ"})
        if attrs:
            ds.attrs.update(attrs)
        return ds


def snapshots_dataset(snapshots: list[dict], solver=None, attrs: dict | None = None):
    """xarray Dataset of state snapshots (:meth:`Solver.snapshot`).

    Variables: ``position`` (snapshot, node, component) mm, ``velocity`` mm/s,
    ``damage`` (snapshot, cohesive) -, ``deleted`` (snapshot, cohesive) 0/1,
    ``stress`` (snapshot, triangle, stress_component) MPa; with ``solver`` also the
    reference ``nodes``, ``triangles`` and ``cohesive`` connectivity.
    """
    import xarray as xr

    t = np.array([s["time"] for s in snapshots])
    ds = xr.Dataset(coords={
        "snapshot_time": ("snapshot", t, {"units": "s", "long_name": "time of the snapshot"}),
        "component": ("component", ["x", "y"], {"units": "1", "long_name": "vector component"}),
        "stress_component": ("stress_component", ["xx", "yy", "xy", "zz"],
                             {"units": "1", "long_name": "Cauchy stress component"}),
    })

    def stack(key):
        return np.stack([s[key] for s in snapshots])

    ds["step"] = ("snapshot", np.array([s["step"] for s in snapshots], np.int64),
                  {"units": "1", "long_name": "time step count"})
    ds["position"] = (("snapshot", "node", "component"), stack("x"),
                      {"units": "mm", "long_name": "current nodal position"})
    ds["velocity"] = (("snapshot", "node", "component"), stack("v"),
                      {"units": "mm/s", "long_name": "nodal velocity"})
    ds["damage"] = (("snapshot", "cohesive"), stack("damage"),
                    {"units": "1", "long_name": "cohesive damage (max of the two points)"})
    ds["deleted"] = (("snapshot", "cohesive"), stack("deleted").astype(np.int8),
                     {"units": "1", "long_name": "cohesive element deleted (1) or not (0)"})
    ds["stress"] = (("snapshot", "triangle", "stress_component"), stack("stress"),
                    {"units": "MPa", "long_name": "Cauchy stress of the triangle"})
    if solver is not None:
        m = solver.model
        ds["nodes"] = (("node", "component"), m.nodes,
                       {"units": "mm", "long_name": "reference nodal position"})
        ds["triangles"] = (("triangle", "corner"), m.triangles,
                           {"units": "1", "long_name": "CPE3 connectivity (0-based)"})
        ds["cohesive_nodes"] = (("cohesive", "cohesive_corner"), m.cohesive,
                                {"units": "1", "long_name": "COH2D4 connectivity (0-based)"})
    ds.attrs.update({"title": "sandrepro explicit snapshots",
                     "units_system": "mm, N, MPa, t, s; energy mJ"})
    if attrs:
        ds.attrs.update(attrs)
    return ds


def write_netcdf(ds, path) -> Path:
    """Write ``ds`` to ``path`` atomically (temporary file + ``os.replace``)."""
    path = Path(path)
    with atomic_path(path) as tmp:
        ds.to_netcdf(tmp, engine="netcdf4")
    return path


def triangle_damage(model, cohesive_damage: np.ndarray) -> np.ndarray:
    """Per-triangle damage (-): the largest damage of the cohesive elements on its edges."""
    out = np.zeros(model.n_triangles)
    if model.cohesive_triangles is not None and len(cohesive_damage):
        ct = np.asarray(model.cohesive_triangles)
        np.maximum.at(out, ct[:, 0], cohesive_damage)
        np.maximum.at(out, ct[:, 1], cohesive_damage)
    return out


def write_vtu(path, model, snapshot: dict, deformed: bool = False) -> Path:
    """VTU snapshot: triangles with damage and stress per cell, displacement per point.

    Points are the reference coordinates (warp by ``displacement`` in ParaView), or
    the current ones with ``deformed=True``. Cell data: ``damage`` (-),
    ``deleted_edges`` (count of deleted cohesive elements on the triangle's edges),
    ``stress_xx/yy/xy/zz`` (MPa), ``material``. Point data: ``displacement`` (mm),
    ``velocity`` (mm/s).
    """
    import meshio

    path = Path(path)
    x = snapshot["x"]
    u = x - model.nodes
    pts = np.zeros((model.n_nodes, 3))
    pts[:, :2] = x if deformed else model.nodes
    pad = np.zeros((model.n_nodes, 1))
    deleted_edges = np.zeros(model.n_triangles)
    if model.cohesive_triangles is not None and len(snapshot["deleted"]):
        ct = np.asarray(model.cohesive_triangles)
        d = snapshot["deleted"].astype(float)
        np.add.at(deleted_edges, ct[:, 0], d)
        np.add.at(deleted_edges, ct[:, 1], d)
    s = snapshot["stress"]
    cell_data = {
        "damage": [triangle_damage(model, snapshot["damage"])],
        "deleted_edges": [deleted_edges],
        "stress_xx": [s[:, 0]], "stress_yy": [s[:, 1]], "stress_xy": [s[:, 2]],
        "stress_zz": [s[:, 3]],
        "material": [model.material_id.astype(np.int32)],
    }
    mesh = meshio.Mesh(
        pts, [("triangle", model.triangles)],
        point_data={"displacement": np.hstack([u, pad]),
                    "velocity": np.hstack([snapshot["v"], pad])},
        cell_data=cell_data,
    )
    with atomic_path(path) as tmp:
        mesh.write(tmp, file_format="vtu")
    return path
