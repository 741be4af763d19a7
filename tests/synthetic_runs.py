"""Synthetic per-case run files (docs/run_output.md) with chosen adhesion curves.

Used by the dataset, claims, figure and report tests. Every curve is built from a few
shape parameters (peak, where it rises, where it peaks, where it ends) so that a test
can flip a paper claim by changing one number. Units: mm, N, s, mJ.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import xarray as xr

from sandrepro.io.run_files import units_attrs

WHEEL_LOAD = 60000.0  # N
TRAVEL = 110.0  # mm
WHEEL_RADIUS = 500.0  # mm
PARTICLE_START = 55.0  # mm


@dataclass
class Curve:
    """Shape of a synthetic adhesion-enhancement history mu(x), x = wheel travel (mm).

    A small bump of height ``contact_level * peak`` during the first contact
    (``contact_mm`` to ``rise_mm``), a smooth rise from ``rise_mm`` to ``peak`` at
    ``peak_mm``, then a linear change to ``end_level * peak`` at the end of travel.
    """

    peak: float = 0.01
    rise_mm: float = 50.0
    peak_mm: float = 70.0
    end_level: float = 0.5
    contact_mm: float = 42.0
    contact_level: float = 0.02
    broken_mm: float = 48.0  # where half of the cohesive elements are deleted
    n_fragments: int = 100  # final number of fragments

    def mu(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        out = np.zeros_like(x)
        bump = (x >= self.contact_mm) & (x < self.rise_mm)
        out[bump] = self.contact_level * self.peak
        rising = (x >= self.rise_mm) & (x < self.peak_mm)
        s = (x[rising] - self.rise_mm) / (self.peak_mm - self.rise_mm)
        out[rising] = self.contact_level * self.peak + (1 - self.contact_level) * self.peak * (
            0.5 - 0.5 * np.cos(np.pi * s)
        )
        after = x >= self.peak_mm
        t = (x[after] - self.peak_mm) / max(TRAVEL - self.peak_mm, 1e-9)
        out[after] = self.peak * (1 + (self.end_level - 1) * t)
        return out

    def fraction_deleted(self, x: np.ndarray) -> np.ndarray:
        """0 before contact, 0.5 at ``broken_mm``, 0.95 by ``rise_mm + 10`` (-)."""
        x = np.asarray(x, dtype=float)
        a = np.clip((x - self.contact_mm) / (self.broken_mm - self.contact_mm), 0, None)
        out = np.where(x < self.broken_mm, 0.5 * a, 0.0)
        late = x >= self.broken_mm
        end = max(self.rise_mm + 10.0, self.broken_mm + 1.0)
        out[late] = 0.5 + 0.45 * np.clip((x[late] - self.broken_mm) / (end - self.broken_mm), 0, 1)
        return out

    def n_frag(self, x: np.ndarray) -> np.ndarray:
        f = self.fraction_deleted(x) / 0.95
        return np.maximum(1, np.floor(1 + (self.n_fragments - 1) * np.clip(f, 0, 1)))


@dataclass
class RunSpec:
    """One synthetic case: names, curve, final fragment placement and diagnostics."""

    study: str
    label: str
    operation: str
    curve: Curve = field(default_factory=Curve)
    n_particles: int = 1
    ahead_fraction: float | None = None  # share of fragments ahead of the wheel at the end
    reach_mm: float = TRAVEL  # where the history stops (< TRAVEL: an unfinished run)
    energy_error: float = 0.01
    kinetic_ratio: float = 0.02
    penetration: float = 0.002
    overlap: tuple[float, float] = (0.002, 0.001)  # largest overlap rail, fragment (mm, end)
    wall_time_s: float = 123.0
    nodes_out: tuple[int, int] = (0, 0)  # particle nodes in the rail, off the model (end)

    @property
    def name(self) -> str:
        return f"{self.study}_{self.label}_{self.operation}"


def _square_mesh(nx: int = 4, ny: int = 3, h: float = 0.25, x0: float = PARTICLE_START):
    """Triangles (each owning its nodes) tiling an nx x ny block of squares of side h (mm)."""
    nodes, tris = [], []
    for i in range(nx):
        for j in range(ny):
            a = np.array([x0 + i * h, j * h])
            for corners in ((0, 1, 2), (0, 2, 3)):
                quad = [a, a + [h, 0], a + [h, h], a + [0, h]]
                tris.append([len(nodes) + k for k in range(3)])
                nodes.extend(quad[c] for c in corners)
    return np.asarray(nodes, dtype=float), np.asarray(tris, dtype=np.int64)


def _snapshots(spec: RunSpec, n_snap: int, rng):
    nodes0, tris = _square_mesh()
    nodes0[:, 0] -= 0.5
    n_tri = tris.shape[0]
    n_coh = 3 * n_tri // 2
    snap_x = np.linspace(40.0, spec.reach_mm, n_snap)
    centres = np.stack([snap_x, np.full(n_snap, WHEEL_RADIUS - 0.01)], axis=1)
    px = np.repeat(nodes0[None], n_snap, axis=0)
    frag = np.zeros((n_snap, n_tri), dtype=np.int64)
    deleted = np.zeros((n_snap, n_coh), dtype=np.int8)
    ahead = 0.0 if spec.ahead_fraction is None else spec.ahead_fraction
    n_ahead = int(round(ahead * n_tri))
    for k in range(n_snap):
        f = float(spec.curve.fraction_deleted(np.array([snap_x[k]]))[0])
        deleted[k, : int(round(f * n_coh))] = 1
        if f > 0.4:  # broken: one fragment per triangle, moved apart
            frag[k] = np.arange(n_tri)
            shift = np.zeros((n_tri, 2))
            # the last snapshot places n_ahead fragments ahead of the wheel contact point
            if k == n_snap - 1:
                target = np.where(
                    np.arange(n_tri) < n_ahead,
                    centres[k, 0] + 0.5 + 0.1 * np.arange(n_tri),
                    centres[k, 0] - 5.0 - 0.2 * np.arange(n_tri),
                )
            else:
                target = PARTICLE_START + 0.3 * np.arange(n_tri) + rng.normal(0, 0.02, n_tri)
            tri_c = nodes0[tris].mean(axis=1)
            shift[:, 0] = target - tri_c[:, 0]
            for t in range(n_tri):
                px[k, tris[t]] = nodes0[tris[t]] + shift[t]
    return snap_x, centres, px, frag, deleted, tris


def write_run(spec: RunSpec, path: Path, n_time: int = 600, seed: int = 0) -> Path:
    """Write one per-case netCDF file for ``spec``; returns ``path``."""
    rng = np.random.default_rng(seed)
    n_pre = 20  # preload: the wheel does not move yet (displacement 0)
    t_end = 0.011
    time = np.linspace(0.0, t_end * spec.reach_mm / TRAVEL, n_time + n_pre)
    x = np.concatenate([np.zeros(n_pre), np.linspace(0.0, spec.reach_mm, n_time)])
    mu = spec.curve.mu(x) + rng.normal(0, 1e-6, x.size)
    n_frag = spec.curve.n_frag(x)
    fd = spec.curve.fraction_deleted(x)
    sign = 1.0 if spec.operation == "traction" else -1.0
    e_int = 10.0 + x
    hist = {
        "wheel_rotation": 0.242 * x / TRAVEL if spec.operation == "traction" else np.zeros_like(x),
        "F_x": sign * mu * WHEEL_LOAD,
        "F_y": -WHEEL_LOAD + 0 * x,
        "M_z": 0 * x,
        "mu": mu,
        "n_fragments": n_frag,
        "mu_per_fragment": mu / n_frag,
        "fraction_deleted": fd,
        "E_kinetic": spec.kinetic_ratio * e_int,
        "E_kinetic_particle": 0.25 * spec.kinetic_ratio * e_int,  # of the nodes' kinetic energy
        "E_kinetic_rail": 0.75 * spec.kinetic_ratio * e_int,
        "E_strain": e_int,
        "E_cohesive": 0.1 * fd,
        "E_fracture": 0.2 * fd,
        "E_viscous": 0.01 * x,
        "E_contact": 0.001 * x,
        "E_friction": 0.05 * x,
        "E_contact_offset": 0.011 * x,
        "W_external": 11.0 + 1.1 * x,
        "energy_balance_error": spec.energy_error * x / TRAVEL,
        "kinetic_to_internal": spec.kinetic_ratio + 0 * x,
        "max_penetration": spec.penetration * x / TRAVEL,
        "max_overlap_rail": spec.overlap[0] * x / TRAVEL,
        "max_overlap_fragment": spec.overlap[1] * x / TRAVEL,
    }
    data_vars = {
        k: ("time", np.asarray(v, dtype=float), units_attrs(k)) for k, v in hist.items()
    }
    coords = {
        "time": ("time", time, units_attrs("time")),
        "wheel_displacement": ("time", x, units_attrs("wheel_displacement")),
    }
    if spec.ahead_fraction is not None:
        snap_x, centres, px, frag, deleted, tris = _snapshots(spec, 6, rng)
        data_vars.update({
            "snapshot_time": (
                "snapshot", t_end * snap_x / TRAVEL, {"units": "s", "long_name": "time"}
            ),
            "snapshot_wheel_displacement": (
                "snapshot", snap_x, {"units": "mm", "long_name": "wheel travel at the snapshot"}
            ),
            "snapshot_wheel_centre": (
                ("snapshot", "xy"), centres, {"units": "mm", "long_name": "wheel centre"}
            ),
            "particle_x": (
                ("snapshot", "node", "xy"), px, {"units": "mm", "long_name": "node positions"}
            ),
            "cohesive_deleted": (
                ("snapshot", "cohesive"), deleted, {"units": "1", "long_name": "1 where deleted"}
            ),
            "fragment_id": (
                ("snapshot", "triangle"), frag, {"units": "1", "long_name": "fragment label"}
            ),
            "triangles": (
                ("triangle", "corner"), tris, {"units": "1", "long_name": "triangle connectivity"}
            ),
        })
    ds = xr.Dataset(data_vars, coords=coords)
    ds.attrs.update({
        "case": spec.name,
        "study": spec.study,
        "label": spec.label,
        "operation": spec.operation,
        "n_particles": spec.n_particles,
        "n_triangles": 24,
        "n_cohesive": 36,
        "wheel_load_N": WHEEL_LOAD,
        "sandrepro_version": "0.1.0",
        "git_commit": "0123abc",
        "config_hash": "cafe0001",
        "wall_time_s": spec.wall_time_s,
        "escaped_particle_nodes": sum(spec.nodes_out),
        "particle_nodes_in_rail": spec.nodes_out[0],
        "particle_nodes_off_model": spec.nodes_out[1],
    })
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    ds.to_netcdf(path, engine="netcdf4")
    return path


# --- paper-like case sets ------------------------------------------------------------------------

SIZES = {"0.71mm": 0.71, "1.00mm": 1.00, "2.00mm": 2.00, "2.80mm": 2.80}


def paper_like_specs() -> list[RunSpec]:
    """The 21 paper cases with curves that agree with every claim of the paper."""
    specs = []
    frags = {"0.71mm": 60, "1.00mm": 120, "2.00mm": 480, "2.80mm": 900}
    for label, n in frags.items():
        if label != "2.80mm":
            specs.append(RunSpec("size", label, "traction", Curve(
                peak=0.001 * n * (1 + 0.05 * SIZES[label]), rise_mm=50, peak_mm=72,
                end_level=0.4, n_fragments=n), ahead_fraction=0.1))
        big = SIZES[label] >= 2.0
        specs.append(RunSpec("size", label, "braking", Curve(
            peak=0.00025 * n, rise_mm=62, peak_mm=108 if big else 80,
            end_level=1.0 if big else 0.95, n_fragments=n), ahead_fraction=0.85))
    for label, peak in {"1to1": 0.12, "2to1": 0.118, "3to1": 0.125, "4to1": 0.121}.items():
        specs.append(RunSpec("shape", label, "traction", Curve(peak=peak, n_fragments=120)))
    for label, (peak, at) in {"1to1": (0.025, 78), "2to1": (0.027, 80), "3to1": (0.04, 96),
                              "4to1": (0.045, 100)}.items():
        specs.append(RunSpec("shape", label, "braking", Curve(
            peak=peak, rise_mm=62, peak_mm=at, end_level=0.98, n_fragments=120)))
    for label, count in {"case1": 1, "case2": 4, "case3": 8}.items():
        specs.append(RunSpec("number", label, "traction",
                             Curve(peak=0.5 + 0.01 * count, n_fragments=480), n_particles=count))
        end = 1.0 if count == 1 else 0.7
        specs.append(RunSpec("number", label, "braking", Curve(
            peak=0.12, rise_mm=62, peak_mm=100, end_level=end, n_fragments=480), n_particles=count,
            ahead_fraction=0.8 if label == "case2" else None))
    return specs


def write_runs(specs: list[RunSpec], directory: Path) -> dict[str, list[Path]]:
    """Write every spec under ``directory``; paths grouped by study (config order kept)."""
    out: dict[str, list[Path]] = {}
    for i, s in enumerate(specs):
        out.setdefault(s.study, []).append(write_run(s, Path(directory) / f"{s.name}.nc", seed=i))
    return out


def case_info(specs: list[RunSpec]) -> dict[str, dict]:
    """Particle axes and counts by case name, as :func:`sandrepro.analysis.datasets.case_info`
    gives."""
    axes = {"1to1": (1.0, 1.0), "2to1": (1.36, 0.68), "3to1": (1.8, 0.6), "4to1": (2.0, 0.5)}
    number = {"case1": 2.0, "case2": 1.0, "case3": 0.71}
    out = {}
    for s in specs:
        if s.study == "size":
            major = minor = SIZES[s.label]
        elif s.study == "shape":
            major, minor = axes[s.label]
        else:
            major = minor = number[s.label]
        out[s.name] = {"major_mm": major, "minor_mm": minor, "particle_count": s.n_particles}
    return out
