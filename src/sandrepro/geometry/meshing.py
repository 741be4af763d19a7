"""Particle and rail meshes with the gmsh Python API.

Lengths are in mm. The rail top is the line y = 0, the wheel's initial contact
point is x = 0 and the wheel moves towards +x.

Particle meshes (calibration, see docs/meshes.md)
-------------------------------------------------
The paper's Table 3 counts come from Abaqus' mesher at a 0.1 mm seed. gmsh gives
other counts for the same nominal size. With the Frontal-Delaunay algorithm
(``Mesh.Algorithm = 6``), interior size ``h`` and the boundary seeded uniformly at
``boundary_seed_factor * h`` (default 1.15), all seven Table 3 counts fall within
4.1 % (gmsh 4.15). The factor is one number for every mesh, not a per-mesh tweak.
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass

import numpy as np

from sandrepro.geometry.cohesive_insertion import CohesiveMesh, insert_cohesive

DEFAULT_ALGORITHM = 6
DEFAULT_BOUNDARY_SEED_FACTOR = 1.15


@contextlib.contextmanager
def _gmsh_session(name: str):
    import gmsh

    owns = not gmsh.isInitialized()
    if owns:
        gmsh.initialize(readConfigFiles=False)
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.model.add(name)
    try:
        yield gmsh
    finally:
        gmsh.model.remove()
        if owns:
            gmsh.finalize()


def ellipse_perimeter(major: float, minor: float) -> float:
    """Perimeter (mm) of an ellipse with full axes ``major`` and ``minor`` (Ramanujan II)."""
    a, b = major / 2.0, minor / 2.0
    h = ((a - b) / (a + b)) ** 2
    return math.pi * (a + b) * (1.0 + 3.0 * h / (10.0 + math.sqrt(4.0 - 3.0 * h)))


def _triangles_from_gmsh(gmsh) -> tuple[np.ndarray, np.ndarray]:
    tags, coords, _ = gmsh.model.mesh.getNodes()
    order = np.argsort(tags)
    tags = tags[order]
    xy = coords.reshape(-1, 3)[order, :2]
    types, _, conn = gmsh.model.mesh.getElements(2)
    tri_conn = [c for t, c in zip(types, conn) if t == 2]
    if not tri_conn:
        raise RuntimeError("gmsh produced no triangles")
    tri = np.searchsorted(tags, np.concatenate(tri_conn)).reshape(-1, 3)
    used = np.unique(tri)
    remap = -np.ones(xy.shape[0], dtype=np.int64)
    remap[used] = np.arange(used.size)
    return xy[used].copy(), remap[tri]


def mesh_ellipse(
    major: float,
    minor: float,
    size: float = 0.1,
    center: tuple[float, float] = (0.0, 0.0),
    algorithm: int = DEFAULT_ALGORITHM,
    boundary_seed_factor: float = DEFAULT_BOUNDARY_SEED_FACTOR,
) -> tuple[np.ndarray, np.ndarray]:
    """Conforming triangle mesh of an ellipse (a circle when ``major == minor``).

    Parameters
    ----------
    major, minor : full axes, mm; the major axis lies along x.
    size : element size, mm.
    center : centre, mm.
    algorithm : gmsh ``Mesh.Algorithm`` (6 = Frontal-Delaunay).
    boundary_seed_factor : boundary node spacing over ``size``.

    Returns
    -------
    nodes (n, 2) mm and triangles (m, 3), counter-clockwise.
    """
    if not (major > 0 and minor > 0 and size > 0):
        raise ValueError(f"axes and size must be positive, got {major}, {minor}, {size}")
    if minor > major:
        raise ValueError(f"major axis {major} is shorter than minor axis {minor}")
    with _gmsh_session("particle") as gmsh:
        gmsh.model.occ.addDisk(center[0], center[1], 0.0, major / 2.0, minor / 2.0)
        gmsh.model.occ.synchronize()
        n_seg = max(3, round(ellipse_perimeter(major, minor) / (size * boundary_seed_factor)))
        for _, tag in gmsh.model.getEntities(1):
            gmsh.model.mesh.setTransfiniteCurve(tag, n_seg + 1)
        gmsh.option.setNumber("Mesh.MeshSizeMin", size)
        gmsh.option.setNumber("Mesh.MeshSizeMax", size)
        gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
        gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
        gmsh.option.setNumber("Mesh.Algorithm", algorithm)
        gmsh.model.mesh.generate(2)
        nodes, tri = _triangles_from_gmsh(gmsh)
    # The boundary polygon need not have a node on every axis extreme: shift it
    # so that its lowest node and its horizontal mid-extent match the ellipse's.
    nodes[:, 0] += center[0] - 0.5 * (nodes[:, 0].min() + nodes[:, 0].max())
    nodes[:, 1] += (center[1] - minor / 2.0) - nodes[:, 1].min()
    from sandrepro.geometry.cohesive_insertion import orient_counterclockwise

    return nodes, orient_counterclockwise(nodes, tri)


@dataclass(frozen=True)
class ParticleSpec:
    """One particle: full axes (mm), major along the rail; a circle has equal axes."""

    major: float
    minor: float

    @classmethod
    def from_config(cls, entry: dict) -> ParticleSpec:
        if "diameter" in entry:
            d = float(entry["diameter"])
            return cls(d, d)
        major, minor = (float(v) for v in entry["axes"])
        return cls(major, minor)


def particle_centres(
    specs: list[ParticleSpec], start: float, gap: float, initial_gap: float = 0.0
) -> np.ndarray:
    """Centres (n, 2) mm of particles laid in a row on the rail top (y = 0).

    The first centre is ``start`` mm ahead of the wheel's initial contact point;
    each next particle is ``gap`` mm (surface to surface) further ahead, and every
    particle sits ``initial_gap`` mm above the rail.
    """
    centres = []
    x = start
    for i, s in enumerate(specs):
        if i > 0:
            x += specs[i - 1].major / 2.0 + gap + s.major / 2.0
        centres.append((x, s.minor / 2.0 + initial_gap))
    return np.asarray(centres, dtype=np.float64).reshape(-1, 2)


def mesh_particles(
    specs: list[ParticleSpec],
    centres: np.ndarray,
    size: float = 0.1,
    algorithm: int = DEFAULT_ALGORITHM,
    boundary_seed_factor: float = DEFAULT_BOUNDARY_SEED_FACTOR,
) -> CohesiveMesh:
    """Mesh each particle at its centre and insert cohesive elements (none between particles)."""
    all_nodes, all_tri, owner = [], [], []
    offset = 0
    for k, (spec, c) in enumerate(zip(specs, centres)):
        nodes, tri = mesh_ellipse(
            spec.major,
            spec.minor,
            size,
            (float(c[0]), float(c[1])),
            algorithm,
            boundary_seed_factor,
        )
        all_nodes.append(nodes)
        all_tri.append(tri + offset)
        owner.append(np.full(tri.shape[0], k, dtype=np.int64))
        offset += nodes.shape[0]
    return insert_cohesive(np.vstack(all_nodes), np.vstack(all_tri), np.concatenate(owner))


@dataclass(frozen=True)
class RailMesh:
    """Graded triangle mesh of the rail, top at y = 0, bottom at y = -depth (mm).

    Attributes
    ----------
    nodes : (n, 2) mm; triangles : (m, 3) counter-clockwise.
    top_nodes : indices on y = 0, sorted by x. bottom_nodes : indices on y = -depth.
    top_edges : (k, 2) edges on y = 0, rail on their left.
    """

    nodes: np.ndarray
    triangles: np.ndarray
    top_nodes: np.ndarray
    bottom_nodes: np.ndarray
    top_edges: np.ndarray

    @property
    def n_triangles(self) -> int:
        return int(self.triangles.shape[0])

    @property
    def n_nodes(self) -> int:
        return int(self.nodes.shape[0])

    def edge_lengths(self) -> np.ndarray:
        """Lengths (mm) of every triangle edge."""
        p = self.nodes[self.triangles]
        return np.linalg.norm(p - np.roll(p, -1, axis=1), axis=2).ravel()


def mesh_rail(
    x_min: float,
    x_max: float,
    depth: float,
    fine_x_min: float,
    fine_x_max: float,
    fine_size: float = 0.1,
    surface_size: float = 1.0,
    depth_size: float = 4.0,
    grading_distance: float = 15.0,
    algorithm: int = DEFAULT_ALGORITHM,
) -> RailMesh:
    """Graded rail mesh.

    The size is ``fine_size`` on the top surface over ``[fine_x_min, fine_x_max]``,
    ``surface_size`` on the rest of the top surface, and grows linearly with the
    distance from the top to ``depth_size`` at ``grading_distance`` mm and beyond.
    """
    if not x_min < fine_x_min < fine_x_max < x_max:
        raise ValueError("need x_min < fine_x_min < fine_x_max < x_max")
    with _gmsh_session("rail") as gmsh:
        occ = gmsh.model.occ
        occ.addRectangle(x_min, -depth, 0.0, x_max - x_min, depth)
        occ.synchronize()
        # Points on the top edge bound the fine stretch.
        p_fine0 = occ.addPoint(fine_x_min, 0.0, 0.0)
        p_fine1 = occ.addPoint(fine_x_max, 0.0, 0.0)
        occ.fragment([(2, 1)], [(0, p_fine0), (0, p_fine1)])
        occ.synchronize()
        top_fine, top_rest = [], []
        for _, tag in gmsh.model.getEntities(1):
            xmn, ymn, _, xmx, ymx, _ = gmsh.model.getBoundingBox(1, tag)
            if abs(ymn) < 1e-5 and abs(ymx) < 1e-5:
                mid = 0.5 * (xmn + xmx)
                (top_fine if fine_x_min < mid < fine_x_max else top_rest).append(tag)
        field = gmsh.model.mesh.field
        d_fine = field.add("Distance")
        field.setNumbers(d_fine, "CurvesList", top_fine)
        field.setNumber(d_fine, "Sampling", max(200, int((fine_x_max - fine_x_min) / fine_size)))
        t_fine = field.add("Threshold")
        field.setNumber(t_fine, "InField", d_fine)
        field.setNumber(t_fine, "SizeMin", fine_size)
        field.setNumber(t_fine, "SizeMax", depth_size)
        field.setNumber(t_fine, "DistMin", 0.0)
        field.setNumber(t_fine, "DistMax", grading_distance)
        d_rest = field.add("Distance")
        field.setNumbers(d_rest, "CurvesList", top_rest)
        field.setNumber(d_rest, "Sampling", 400)
        t_rest = field.add("Threshold")
        field.setNumber(t_rest, "InField", d_rest)
        field.setNumber(t_rest, "SizeMin", surface_size)
        field.setNumber(t_rest, "SizeMax", depth_size)
        field.setNumber(t_rest, "DistMin", 0.0)
        field.setNumber(t_rest, "DistMax", grading_distance)
        f_min = field.add("Min")
        field.setNumbers(f_min, "FieldsList", [t_fine, t_rest])
        field.setAsBackgroundMesh(f_min)
        gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
        gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
        gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
        gmsh.option.setNumber("Mesh.Algorithm", algorithm)
        gmsh.model.mesh.generate(2)
        nodes, tri = _triangles_from_gmsh(gmsh)
    from sandrepro.geometry.cohesive_insertion import orient_counterclockwise

    tri = orient_counterclockwise(nodes, tri)
    tol = 1e-9 * max(1.0, depth)
    top = np.flatnonzero(np.abs(nodes[:, 1]) < tol)
    top = top[np.argsort(nodes[top, 0])]
    bottom = np.flatnonzero(np.abs(nodes[:, 1] + depth) < tol)
    on_top = np.abs(nodes[:, 1]) < tol
    a = tri.ravel()
    b = tri[:, [1, 2, 0]].ravel()
    sel = on_top[a] & on_top[b]
    top_edges = np.stack([a[sel], b[sel]], axis=1)
    return RailMesh(nodes, tri, top, bottom, top_edges)
