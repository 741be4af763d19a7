"""The rail: a graded triangle mesh of its top layer, meshed with gmsh.

Lengths are in mm. The rail top is the line y = 0 (the contact surface), its bottom
y = -depth; the mesh is fine on the stretch of the top that the wheel rolls over
with particles and grows coarser with the distance from the top.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sandrepro.geometry.gmsh_session import DEFAULT_ALGORITHM, gmsh_session, triangles_from_gmsh
from sandrepro.geometry.triangle_mesh import TriangleMeshCounts, orient_counterclockwise


@dataclass(frozen=True)
class RailMesh(TriangleMeshCounts):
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

    def edge_lengths(self) -> np.ndarray:
        """Lengths (mm) of every triangle edge."""
        p = self.nodes[self.triangles]
        return np.linalg.norm(p - np.roll(p, -1, axis=1), axis=2).ravel()


def graded_size_field(field, curves: list[int], sampling: int, size_min: float,
                      size_max: float, distance: float) -> int:
    """Add a gmsh size field growing linearly away from ``curves``; return its tag.

    A ``Distance`` field to the curves (``sampling`` points per curve) feeds a
    ``Threshold`` field: size ``size_min`` (mm) on the curves, rising linearly to
    ``size_max`` (mm) at ``distance`` (mm) and beyond. ``field`` is
    ``gmsh.model.mesh.field``.
    """
    d = field.add("Distance")
    field.setNumbers(d, "CurvesList", curves)
    field.setNumber(d, "Sampling", sampling)
    t = field.add("Threshold")
    field.setNumber(t, "InField", d)
    field.setNumber(t, "SizeMin", size_min)
    field.setNumber(t, "SizeMax", size_max)
    field.setNumber(t, "DistMin", 0.0)
    field.setNumber(t, "DistMax", distance)
    return t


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
    with gmsh_session("rail") as gmsh:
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
        t_fine = graded_size_field(
            field, top_fine, max(200, int((fine_x_max - fine_x_min) / fine_size)),
            fine_size, depth_size, grading_distance,
        )
        t_rest = graded_size_field(
            field, top_rest, 400, surface_size, depth_size, grading_distance
        )
        f_min = field.add("Min")
        field.setNumbers(f_min, "FieldsList", [t_fine, t_rest])
        field.setAsBackgroundMesh(f_min)
        gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
        gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
        gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
        gmsh.option.setNumber("Mesh.Algorithm", algorithm)
        gmsh.model.mesh.generate(2)
        nodes, tri = triangles_from_gmsh(gmsh)
    return rail_from_triangles(nodes, orient_counterclockwise(nodes, tri), depth)


def rail_from_triangles(nodes: np.ndarray, triangles: np.ndarray, depth: float) -> RailMesh:
    """The :class:`RailMesh` of counter-clockwise ``triangles`` on ``nodes`` (mm).

    Finds the top (y = 0, sorted by x) and bottom (y = -``depth``) nodes and the top edges,
    in the order the mesher gives them; a rail read back from its mesh file
    (:func:`sandrepro.io.mesh_files.read_rail_mesh`) is the same rail, array for array.
    """
    nodes = np.asarray(nodes, dtype=np.float64)
    tri = np.asarray(triangles, dtype=np.int64)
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
