"""What to solve: the explicit model over flat arrays, its rigid platens, mass-scaling results.

Units: mm, N, MPa, t, s. Plane strain, thickness ``t`` (1 mm).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from sandrepro.geometry.triangle_mesh import TriangleMeshCounts
from sandrepro.materials.traction_separation import params_array

#: Abaqus/Explicit bulk-viscosity defaults (linear, quadratic).
DEFAULT_BULK_VISCOSITY = (0.06, 1.2)


@dataclass
class RigidPlane:
    """A rigid flat platen in frictionless penalty contact with some nodes.

    Attributes
    ----------
    point : (2,) a point of the plane at t = 0, mm.
    normal : (2,) normal pointing into the body (normalised here).
    nodes : node indices that may touch it.
    stiffness : penalty per node, N/mm.
    velocity : (2,) platen velocity at full amplitude, mm/s (ramped like the
        prescribed velocities).
    """

    point: np.ndarray
    normal: np.ndarray
    nodes: np.ndarray
    stiffness: float
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(2))


@dataclass
class Model(TriangleMeshCounts):
    """An explicit model over flat arrays (units mm, N, MPa, t, s).

    Attributes
    ----------
    nodes : (n, 2) reference coordinates, mm.
    triangles : (m, 3) CPE3 connectivity, counter-clockwise.
    materials : (n_mat, 3) rows ``[E (MPa), nu (-), rho (t/mm^3)]``.
    material_id : (m,) row of ``materials`` per triangle (default all 0).
    cohesive : (k, 4) COH2D4 connectivity (may be empty).
    cohesive_params : (8,) or (9,) ``[k_n, k_s, N_max, S_max, G_n, G_s, eta, t]``
        (:func:`sandrepro.materials.traction_separation.params_array`), or one such row per cohesive
        set, (n_sets, 8 or 9).
    cohesive_set : (k,) row of ``cohesive_params`` for each cohesive element
        (default all 0).
    cohesive_triangles : (k, 2) triangles on either side (outputs only), optional.
    thickness : out-of-plane thickness, mm.
    fixed : (n, 2) bool, dofs held at zero displacement.
    prescribed : (n, 2) bool, dofs with a prescribed velocity.
    prescribed_velocity : (n, 2) the velocity at full amplitude, mm/s.
    external_force : (n, 2) constant nodal forces at full amplitude, N.
    ramp_time : s, smooth-step rise of prescribed velocities and platen velocities
        (0 = step).
    ramp_start : s, when that rise starts (before it they are at rest).
    load_ramp_time : s, smooth-step rise of the external forces (0 = step).
    bulk_viscosity : ``(b1, b2)``, linear and quadratic coefficients (Abaqus
        defaults 0.06, 1.2; ``(0, 0)`` switches it off).
    planes : rigid platens.
    initial_velocity : (n, 2) mm/s, optional.
    """

    nodes: np.ndarray
    triangles: np.ndarray
    materials: np.ndarray
    material_id: np.ndarray | None = None
    cohesive: np.ndarray | None = None
    cohesive_params: np.ndarray | None = None
    cohesive_set: np.ndarray | None = None
    cohesive_triangles: np.ndarray | None = None
    thickness: float = 1.0
    fixed: np.ndarray | None = None
    prescribed: np.ndarray | None = None
    prescribed_velocity: np.ndarray | None = None
    external_force: np.ndarray | None = None
    ramp_time: float = 0.0
    ramp_start: float = 0.0
    load_ramp_time: float = 0.0
    bulk_viscosity: tuple[float, float] = DEFAULT_BULK_VISCOSITY
    planes: list[RigidPlane] = field(default_factory=list)
    initial_velocity: np.ndarray | None = None

    def __post_init__(self):
        self.nodes = np.ascontiguousarray(self.nodes, dtype=np.float64)[:, :2].copy()
        n = self.nodes.shape[0]
        self.triangles = np.ascontiguousarray(self.triangles, dtype=np.int64)
        m = self.triangles.shape[0]
        self.materials = np.atleast_2d(np.asarray(self.materials, dtype=np.float64))
        if self.material_id is None:
            self.material_id = np.zeros(m, dtype=np.int64)
        self.material_id = np.ascontiguousarray(self.material_id, dtype=np.int64)
        if self.cohesive is None:
            self.cohesive = np.zeros((0, 4), dtype=np.int64)
        self.cohesive = np.ascontiguousarray(self.cohesive, dtype=np.int64).reshape(-1, 4)
        if self.cohesive_params is None:
            self.cohesive_params = params_array(thickness=self.thickness)
        self.cohesive_params = np.asarray(self.cohesive_params, dtype=np.float64)
        if self.cohesive_set is None:
            self.cohesive_set = np.zeros(self.cohesive.shape[0], dtype=np.int64)
        self.cohesive_set = np.ascontiguousarray(self.cohesive_set, dtype=np.int64)
        n_sets = 1 if self.cohesive_params.ndim == 1 else self.cohesive_params.shape[0]
        cs = self.cohesive_set
        if cs.shape != (self.cohesive.shape[0],) or (
                cs.size and not 0 <= cs.min() <= cs.max() < n_sets):
            raise ValueError("cohesive_set must give a row of cohesive_params per element")
        for name in ("fixed", "prescribed"):
            val = getattr(self, name)
            setattr(self, name, np.zeros((n, 2), bool) if val is None else np.asarray(val, bool))
        for name in ("prescribed_velocity", "external_force", "initial_velocity"):
            val = getattr(self, name)
            setattr(self, name, np.zeros((n, 2)) if val is None
                    else np.asarray(val, dtype=np.float64).reshape(n, 2))
        if (self.fixed & self.prescribed).any():
            raise ValueError("a dof is both fixed and prescribed")
        if self.material_id.max(initial=0) >= self.materials.shape[0]:
            raise ValueError("material_id refers to a missing material")

    @property
    def n_cohesive(self) -> int:
        return int(self.cohesive.shape[0])

    @classmethod
    def from_mesh(cls, mesh, E: float = 63000.0, nu: float = 0.22, rho: float = 2.5e-9,
                  cohesive: bool = True, **kwargs) -> Model:
        """Model of one material on a :class:`~sandrepro.geometry.cohesive_insertion.CohesiveMesh`.

        Parameters
        ----------
        mesh : CohesiveMesh, or a ``(nodes, triangles)`` tuple (no cohesive elements).
        E, nu, rho : MPa, -, t/mm^3 (paper quartz by default).
        cohesive : keep the mesh's cohesive elements.
        kwargs : further :class:`Model` fields.
        """
        if isinstance(mesh, tuple):
            nodes, tri = mesh
            return cls(nodes, tri, np.array([[E, nu, rho]]), **kwargs)
        return cls(mesh.nodes, mesh.triangles, np.array([[E, nu, rho]]),
                   cohesive=mesh.cohesive if cohesive else None,
                   cohesive_triangles=mesh.cohesive_triangles if cohesive else None,
                   **kwargs)



@dataclass
class MassScaling:
    """Result of fixed mass scaling: ``factor`` per triangle, added mass (t and %)."""

    target_dt: float
    factor: np.ndarray
    added_mass: float
    added_percent: float
    n_scaled: int

