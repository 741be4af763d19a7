r"""The prepared model: element colourings, masses, the stable increment, state and energies.

:class:`Solver` turns a :class:`~sandrepro.solver.model.Model` into the flat arrays the
integrator (:mod:`sandrepro.solver.integrator`) takes: triangles ordered owned-first then
by colour and cohesive elements by colour (race-free parallel scatter), reference
shape-function gradients, lumped masses (optionally mass-scaled), bulk-viscosity
coefficients, and the stable increment. It gives the initial
:class:`~sandrepro.solver.state.State`, advances it (:meth:`Solver.advance`,
:meth:`Solver.run` with a :class:`~sandrepro.solver.history.History`) and evaluates its
energies.

Energies
--------
``kinetic = sum m |v^n|^2 / 2`` and ``kinetic_cd = sum m v^{n-1/2} . v^{n+1/2} / 2``
(the kinetic energy of the exact discrete work identity); ``strain``, ``cohesive``,
``contact``, ``viscous`` and ``external_work`` come from the integrator's accumulators,
``fracture = sum(dissipated)``. ``total = kinetic_cd + strain + cohesive + contact +
fracture + viscous - external_work`` is constant; the reported error is
``|total - total(0)| / max(kinetic, strain, |external_work|, |total(0)|, tiny)``.

Units: mm, N, MPa, t, s; energy mJ (N mm).
"""

from __future__ import annotations

import math
import time as _time

import numba
import numpy as np

from sandrepro.elements import triangle as bk
from sandrepro.elements.cohesive import DAMAGE_DELETE, cohesive_stiffness_dt
from sandrepro.solver import integrator
from sandrepro.solver.amplitude import smooth_step
from sandrepro.solver.history import History
from sandrepro.solver.integrator import Boundary, Bulk, Cohesive, Planes, WheelStep
from sandrepro.solver.model import MassScaling, Model
from sandrepro.solver.state import (
    ACC_E_COH,
    ACC_E_CONTACT,
    ACC_E_STRAIN,
    ACC_E_VISC,
    ACC_SIZE,
    ACC_W_EXT,
    MAX_LEVELS,
    State,
)

#: Default safety factor on the combined stable estimate. Measured against the exact
#: critical increment of the lumped-mass meshes (power iteration, verify case
#: ``stable-increment``, docs/solver.md): the estimate is 0.67-0.78 of it for bulk-only
#: meshes and 0.94-1.07 with cohesive elements everywhere, so 0.8 keeps the used
#: increment at or below 0.86 of the exact limit.
DEFAULT_SAFETY = 0.8
#: Cohesive elements per parallel work item.
COHESIVE_CHUNK = 512
#: Models with fewer elements (triangles + cohesive) run on one thread by default:
#: a parallel region costs a few microseconds on an idle machine but a scheduler
#: time slice when the cores are shared (40 times slower measured on a loaded
#: 2-core machine for a 1,800-element disc).
PARALLEL_MIN_ELEMENTS = 20000
TINY = 1e-300


def _chunks(ptr: np.ndarray, sets: np.ndarray, size: int):
    """Split each colour block into chunks of at most ``size`` elements of one set.

    ``sets`` is the set of each element, sorted within each colour block. Returns
    chunk boundaries, the first chunk of each colour and the set of each chunk.
    """
    bounds = [0]
    colour_chunks = [0]
    chunk_set = []
    for c in range(ptr.shape[0] - 1):
        s, e = int(ptr[c]), int(ptr[c + 1])
        cuts = [s] + [s + int(i) + 1 for i in np.flatnonzero(np.diff(sets[s:e]))] + [e]
        for a, b in zip(cuts[:-1], cuts[1:]):
            for lo in range(a, b, size):
                bounds.append(min(lo + size, b))
                chunk_set.append(int(sets[a]))
        colour_chunks.append(len(bounds) - 1)
    return (np.asarray(bounds, np.int64), np.asarray(colour_chunks, np.int64),
            np.asarray(chunk_set, np.int64))


def _params_table(params: np.ndarray) -> np.ndarray:
    """Cohesive parameters as (n_sets, 9), the deletion threshold filled in."""
    p = np.atleast_2d(np.asarray(params, dtype=np.float64))
    if p.shape[1] == 8:
        p = np.hstack([p, np.full((p.shape[0], 1), DAMAGE_DELETE)])
    return np.ascontiguousarray(p)


def _planes(planes) -> Planes:
    """The platens as flat arrays (normals normalised)."""
    node_ptr = np.zeros(len(planes) + 1, np.int64)
    node_ptr[1:] = np.cumsum([len(p.nodes) for p in planes])
    return Planes(
        np.array([p.point for p in planes], np.float64).reshape(-1, 2),
        np.array([np.asarray(p.normal, float) / np.linalg.norm(p.normal) for p in planes],
                 np.float64).reshape(-1, 2),
        np.array([p.velocity for p in planes], np.float64).reshape(-1, 2),
        np.array([p.stiffness for p in planes], np.float64),
        node_ptr,
        np.concatenate([np.asarray(p.nodes, np.int64) for p in planes])
        if planes else np.zeros(0, np.int64),
    )


def _boundary(model: Model) -> Boundary:
    """Prescribed and loaded dofs (flat dof numbers ``2 node + component``) and their ramps."""
    pres = np.flatnonzero(model.prescribed.ravel()).astype(np.int64)
    loads = np.flatnonzero((model.external_force.ravel() != 0)
                           & ~model.fixed.ravel() & ~model.prescribed.ravel())
    return Boundary(pres, model.prescribed_velocity.ravel()[pres].copy(),
                    loads.astype(np.int64), model.external_force.ravel()[loads].copy(),
                    float(model.ramp_time), float(model.ramp_start),
                    float(model.load_ramp_time))


def spring_stable_dt(mass, stiffness):
    """Central-difference limit (s) of point masses ``mass`` (t) on springs ``stiffness`` (N/mm).

    ``2 sqrt(m / k)``: the undamped oscillator ``m u'' = -k u`` stays bounded for
    ``omega dt <= 2``. For two free masses on one spring pass the pair's mass
    ``m_1 m_2 / (m_1 + m_2)``. numpy equivalent of itself; arrays or scalars.
    """
    return 2.0 * np.sqrt(mass / stiffness)


class Solver:
    """A :class:`~sandrepro.solver.model.Model` prepared for the integrator.

    Parameters
    ----------
    model : Model
    safety : float
        Safety factor on the estimated stable increment (default
        :data:`DEFAULT_SAFETY`).
    dt : float, optional
        Time increment (s); default ``safety * dt_estimate``. A larger value than the
        stable estimate raises unless ``allow_unstable``.
    threads : int, optional
        numba threads for :meth:`advance`; default 1 below
        :data:`PARALLEL_MIN_ELEMENTS` elements, else the current numba setting.
    mass_scaling_dt : float, optional
        Target increment (s) for fixed mass scaling: every triangle whose
        ``safety * dt_e`` is below it gets its density scaled by
        ``(target / (safety dt_e))^2``; if the cohesive or contact springs still
        limit, all densities are scaled uniformly until they do not.

    Attributes
    ----------
    dt_bulk, dt_cohesive, dt_contact : float
        Stable estimates (s) of the triangles (``min_e L_e / c_d`` with the
        bulk-viscosity factor), of the cohesive springs and of the platens.
    dt_stable : float
        Combined estimate ``(dt_bulk^-2 + dt_cohesive^-2 + dt_contact^-2)^-1/2``
        (the frequencies of the element, cohesive and contact springs meeting at a
        node add in square), before the safety factor.
    dt : float
        The increment used.
    mass_scaling : MassScaling or None
    bulk, bc, coh, pl : the integrator's :data:`~sandrepro.solver.integrator.Bulk`,
        :data:`~sandrepro.solver.integrator.Boundary`,
        :data:`~sandrepro.solver.integrator.Cohesive` and
        :data:`~sandrepro.solver.integrator.Planes`.
    """

    def __init__(self, model: Model, safety: float = DEFAULT_SAFETY, dt: float | None = None,
                 mass_scaling_dt: float | None = None, allow_unstable: bool = False,
                 threads: int | None = None, node_level: np.ndarray | None = None):
        self.model = model
        self.threads = threads
        self.safety = float(safety)
        nl = (np.zeros(model.n_nodes, np.int64) if node_level is None
              else np.asarray(node_level, np.int64).reshape(-1))
        if nl.size != model.n_nodes or (nl < 0).any() or (nl >= MAX_LEVELS).any():
            raise ValueError(f"node_level needs one level in 0..{MAX_LEVELS - 1} per node "
                             f"({model.n_nodes})")
        #: Level of each node (it steps at ``2^l dt``; 0 = every step).
        self.node_level = nl
        level = bk.cadence_levels(model.triangles, nl)
        tri_ptr, coh_ptr, slow_ptr, level_colour_ptr = self._order_elements(level)
        tri = model.triangles[self.tri_order]
        mat_id = model.material_id[self.tri_order]
        grad, area, length = bk.reference_geometry(model.nodes, tri)
        if (area <= 0).any():
            raise ValueError(f"{int((area <= 0).sum())} triangles have non-positive area")
        self.area = area
        self.length = length
        coh = np.ascontiguousarray(model.cohesive[self.coh_order])
        mass, dt_e = self._masses(tri, mat_id, coh, mass_scaling_dt)
        self._set_increment(dt_e, coh, mass, dt, allow_unstable)
        self.mass = mass
        inv_mass = np.repeat((1.0 / mass)[:, None], 2, axis=1)
        inv_mass[model.fixed | model.prescribed] = 0.0
        self.inv_mass = inv_mass
        t = float(model.thickness)
        b1, b2 = (float(b) for b in model.bulk_viscosity)
        lame = np.array([bk.lame(E, nu) for E, nu in model.materials[:, :2]]).reshape(-1, 2)
        visc = bk.viscosity_coefficients(length, mat_id, model.materials, self.density, t,
                                         b1, b2)
        self.bulk = Bulk(tri, grad, area * t, mat_id, lame, visc, tri_ptr, inv_mass,
                         mass, nl if (nl > 0).any() else np.zeros(0, np.int64), slow_ptr,
                         level_colour_ptr, False,
                         bk.element_constants(grad, area * t, mat_id, lame, visc))
        #: Cadence level of each triangle (solver order): the smallest of its nodes'.
        self.triangle_level = level[self.tri_order]
        #: Share of the triangle evaluations per step that subcycling leaves (1 without).
        self.element_update_fraction = (float(np.mean(0.5 ** self.triangle_level))
                                        if level.size else 1.0)
        self.bc = _boundary(model)
        chunk_ptr, colour_chunk, chunk_set = _chunks(
            coh_ptr, model.cohesive_set[self.coh_order], COHESIVE_CHUNK)
        self.coh = Cohesive(coh, self.coh_params, chunk_ptr, colour_chunk, chunk_set)
        self.pl = _planes(model.planes)
        self.n_tri_colours = int(tri_ptr.size - 2)  # colours of the shared-node triangles
        self.n_coh_colours = int(coh_ptr.size - 1)
        self.timing = {"bulk": 0.0, "cohesive": 0.0, "run": 0.0}

    # -- preparation -------------------------------------------------------------
    def _order_elements(self, level: np.ndarray):
        """Triangles owned-first then by colour, cohesive elements by colour (sets contiguous).

        Triangles of ``level`` > 0 (subcycled) come after the others, by level, each level
        coloured on its own. Sets ``tri_order``, ``coh_order`` and ``coh_params``; returns
        the triangle colour pointer (level 0), the cohesive colour pointer, and the colour
        pointer and level of each subcycled colour.
        """
        model = self.model
        n = model.n_nodes
        fast = np.flatnonzero(level == 0)
        order, tri_ptr = bk.order_triangles(model.triangles[fast], n)
        parts, slow_ptr, level_colour_ptr = [fast[order]], [fast.size], [0, 0]
        for lv in range(1, MAX_LEVELS):
            idx = np.flatnonzero(level == lv)
            if idx.size:
                o, ptr = bk.greedy_colouring(model.triangles[idx], n)
                parts.append(idx[o])
                slow_ptr.extend(slow_ptr[-1] + ptr[1:])
            level_colour_ptr.append(len(slow_ptr) - 1)
        self.tri_order = np.concatenate(parts).astype(np.int64)
        slow_ptr = np.asarray(slow_ptr, np.int64)
        level_colour_ptr = np.asarray(level_colour_ptr, np.int64)
        self.coh_order, coh_ptr = bk.greedy_colouring(model.cohesive, n)
        for c in range(coh_ptr.size - 1):  # sets contiguous within each colour
            blk = self.coh_order[coh_ptr[c]:coh_ptr[c + 1]]
            self.coh_order[coh_ptr[c]:coh_ptr[c + 1]] = blk[
                np.argsort(model.cohesive_set[blk], kind="stable")]
        self.coh_params = _params_table(model.cohesive_params)
        return tri_ptr, coh_ptr, slow_ptr, level_colour_ptr

    def _masses(self, tri, mat_id, coh, mass_scaling_dt):
        """Lumped masses (t) and element stable increments (s), mass-scaled to a target.

        Sets ``density`` (t/mm^3 per triangle, scaled) and ``mass_scaling``.
        """
        model = self.model
        n = model.n_nodes
        t = float(model.thickness)
        b1 = float(model.bulk_viscosity[0])
        area, length = self.area, self.length
        rho = model.materials[mat_id, 2].copy()
        self.density = rho
        self.mass_scaling = None
        dt_e = bk.stable_increments(length, mat_id, model.materials, rho, b1)
        mass = bk.lumped_mass(tri, area, rho, t, n)
        if mass_scaling_dt is None:
            return mass, dt_e
        target = float(mass_scaling_dt)
        factor = np.maximum(1.0, (target / (self.safety * dt_e)) ** 2)
        for _ in range(20):
            rho = model.materials[mat_id, 2] * factor
            mass = bk.lumped_mass(tri, area, rho, t, n)
            dt_e = bk.stable_increments(length, mat_id, model.materials, rho, b1)
            est = self._combined(dt_e, coh, mass, model)
            if self.safety * est >= target * (1 - 1e-9):
                break
            factor = factor * (target / (self.safety * est)) ** 2 * (1 + 1e-6)
        m0 = float(bk.lumped_mass(tri, area, model.materials[mat_id, 2], t, n).sum())
        self.density = rho
        self.mass_scaling = MassScaling(target, factor, float(mass.sum()) - m0,
                                        100.0 * (float(mass.sum()) - m0) / m0,
                                        int((factor > 1.0).sum()))
        return mass, dt_e

    def _set_increment(self, dt_e, coh, mass, dt, allow_unstable) -> None:
        """The stable estimates and the increment used (``dt``: given, or the safe one)."""
        self.dt_bulk = float(dt_e.min()) if dt_e.size else np.inf
        self.dt_cohesive = self._cohesive_dt(coh, mass)
        self.dt_contact = self._contact_dt(mass, self.model)
        self.dt_stable = 1.0 / math.sqrt(self.dt_bulk ** -2 + self.dt_cohesive ** -2
                                         + self.dt_contact ** -2)
        if dt is None:
            dt = self.safety * self.dt_stable
        elif dt > self.dt_stable and not allow_unstable:
            raise ValueError(f"dt = {dt:.4g} s exceeds the stable estimate {self.dt_stable:.4g} s")
        self.dt = float(dt)

    # -- stable increment --------------------------------------------------------
    def _combined(self, dt_e, coh, mass, model) -> float:
        db = float(dt_e.min()) if dt_e.size else np.inf
        dc = self._cohesive_dt(coh, mass)
        dp = self._contact_dt(mass, model)
        return 1.0 / math.sqrt(db ** -2 + dc ** -2 + dp ** -2)

    def _cohesive_dt(self, coh, mass) -> float:
        sets = self.model.cohesive_set[self.coh_order]
        dt = np.inf
        for k in np.unique(sets):
            dt = min(dt, float(cohesive_stiffness_dt(self.model.nodes, coh[sets == k], mass,
                                                     self.coh_params[k])))
        return dt

    @staticmethod
    def _contact_dt(mass, model) -> float:
        dt = np.inf
        for p in model.planes:
            if len(p.nodes) and p.stiffness > 0:
                dt = min(dt, float(spring_stable_dt(float(mass[np.asarray(p.nodes)].min()),
                                                      p.stiffness)))
        return dt

    # -- state -------------------------------------------------------------------
    def initial_state(self) -> State:
        """State at t = 0: reference positions, initial velocities, forces evaluated."""
        m = self.model
        n, k = m.n_nodes, m.n_cohesive
        st = State(
            x=m.nodes.copy(), v=m.initial_velocity.copy(), f=np.zeros((n, 2)),
            history=np.zeros((k, 2)), damage=np.zeros((k, 2)), deleted=np.zeros(k, np.bool_),
            dissipated=np.zeros(k), reaction=np.zeros(self.bc.pres_dofs.size),
            plane_force=np.zeros((len(m.planes), 2)), plane_disp=np.zeros((len(m.planes), 2)),
            visc_state=np.zeros((m.n_triangles, 2)), acc=np.zeros(ACC_SIZE),
        )
        st.v[m.fixed] = 0.0
        integrator.initialize(self.bulk, self.bc, self.coh, self.pl, st.arrays(), st.acc,
                              self.dt)
        # stagger: v^{-1/2} = v^0 - dt/2 a^0 (constrained dofs have 1/m = 0; a subcycled
        # node staggers by half its own increment)
        st.v -= 0.5 * self.dt * st.f * self.inv_mass * self.kick_factor(0)[:, None]
        pd = self.bc.pres_dofs
        if pd.size:
            t0 = self.bc.ramp_start
            d0 = smooth_step(0.0 - t0, self.bc.ramp_time)[2]
            dm = smooth_step(-self.dt - t0, self.bc.ramp_time)[2]
            st.v.reshape(-1)[pd] = self.bc.pres_vel * (d0 - dm) / self.dt
        st.dt = self.dt
        e = self.energies(st)
        st.e_total0 = e["kinetic_cd"] + e["strain"] + e["cohesive"] + e["contact"]
        return st

    def triangle_increments(self) -> np.ndarray:
        """Stable increment of each triangle (s, solver order; bulk viscosity included, no
        safety factor): :func:`sandrepro.elements.triangle.stable_increments`."""
        model = self.model
        return bk.stable_increments(self.length, model.material_id[self.tri_order],
                                    model.materials, self.density,
                                    float(model.bulk_viscosity[0]))

    def kick_factor(self, step: int) -> np.ndarray:
        """Per node, the multiple of ``dt`` it is kicked with at ``step``: ``2^l`` at the
        multiples of ``2^l``, else 0 (all ones without subcycling)."""
        ratio = 2 ** self.node_level
        return np.where(step % ratio == 0, ratio, 0).astype(np.float64)

    def half_step_velocities(self, st: State) -> tuple[np.ndarray, np.ndarray]:
        """``(v^{n-1/2}, v^{n+1/2})`` at the current step ``n`` (mm/s).

        A subcycled node between its kicks keeps its velocity (both are ``st.v``)."""
        v_plus = st.v + st.dt * st.f * self.inv_mass * self.kick_factor(st.step)[:, None]
        pd = self.bc.pres_dofs
        if pd.size:
            t0 = self.bc.ramp_start
            d1 = smooth_step(st.time - t0, self.bc.ramp_time)[2]
            d2 = smooth_step(st.time + st.dt - t0, self.bc.ramp_time)[2]
            v_plus.reshape(-1)[pd] = self.bc.pres_vel * (d2 - d1) / st.dt
        return st.v, v_plus

    def velocity(self, st: State) -> np.ndarray:
        """Whole-step velocity ``v^n = (v^{n-1/2} + v^{n+1/2}) / 2`` (mm/s)."""
        vm, vp = self.half_step_velocities(st)
        return 0.5 * (vm + vp)

    def energies(self, st: State) -> dict:
        """Energies (mJ) and the balance error of a state.

        ``kinetic`` is ``sum m |v^n|^2 / 2`` with the whole-step velocity;
        ``kinetic_cd`` is ``sum m v^{n-1/2} . v^{n+1/2} / 2``, the kinetic energy for
        which the central-difference update is an exact work identity
        (``kinetic_cd^{n+1} - kinetic_cd^n = (F^n + F^{n+1}) . dx / 2``); it differs from
        ``kinetic`` by ``dt^2 sum |f|^2 / (8 m)``. The balance uses ``kinetic_cd``, so
        its error measures the accounting (trapezoidal work of nonlinear forces,
        cohesive and contact bookkeeping), not the O(dt^2) oscillation of the
        whole-step kinetic energy.
        """
        acc = st.acc
        vm, vp = self.half_step_velocities(st)
        v = 0.5 * (vm + vp)
        m = self.mass[:, None]
        e = {
            "kinetic": 0.5 * float(np.sum(m * v * v)),
            "kinetic_cd": 0.5 * float(np.sum(m * vm * vp)),
            "strain": float(acc[ACC_E_STRAIN]),
            "cohesive": float(acc[ACC_E_COH]),
            "contact": float(acc[ACC_E_CONTACT]),
            "fracture": float(st.dissipated.sum()),
            "viscous": float(acc[ACC_E_VISC]),
            "external_work": float(acc[ACC_W_EXT]),
        }
        total = (e["kinetic_cd"] + e["strain"] + e["cohesive"] + e["contact"] + e["fracture"]
                 + e["viscous"] - e["external_work"])
        e["total"] = total
        scale = max(e["kinetic"], e["strain"], abs(e["external_work"]), abs(st.e_total0), TINY)
        e["balance_error"] = abs(total - st.e_total0) / scale
        return e

    # -- stepping ----------------------------------------------------------------
    def advance(self, st: State, n_steps: int,
                wheel: WheelStep | None = None) -> tuple[int, bool, WheelStep | None]:
        """Advance ``n_steps`` steps through the compiled loop (:func:`integrator.advance`).

        ``wheel``: the rigid wheel and contact arrays, if the model has them. Returns
        ``(steps done, travel reached, wheel)`` (``wheel`` with a longer pair list when
        it had to grow: keep it).
        """
        if st.dt != self.dt:
            raise ValueError(f"the state was staggered with dt = {st.dt:.6g} s, the solver "
                             f"now has {self.dt:.6g} s: set Solver.dt before initial_state()")
        saved = numba.get_num_threads()
        threads = self.threads
        if threads is None:
            n_el = self.model.n_triangles + self.model.n_cohesive
            threads = 1 if n_el < PARALLEL_MIN_ELEMENTS else saved
        t0 = _time.perf_counter()
        try:
            numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))
            out = integrator.advance(int(n_steps), self.dt, self.bulk, self.bc, self.coh,
                                     self.pl, st.arrays(), st.acc, wheel)
        finally:
            numba.set_num_threads(saved)
        self.timing["run"] += _time.perf_counter() - t0
        return out

    def run(self, st: State, n_steps: int, output_every: int, history=None, callback=None,
            snapshot_every: int | None = None, snapshots=None):
        """Advance ``n_steps`` steps, recording every ``output_every`` steps.

        Parameters
        ----------
        st : State, advanced in place.
        n_steps, output_every : int.
        history : :class:`sandrepro.solver.history.History`, optional (created if None);
            the initial state is recorded when it is empty.
        callback : callable ``(solver, state) -> dict | None``, optional; a dict it
            returns is recorded in the history as extra variables.
        snapshot_every : int, optional; record :meth:`snapshot` into ``snapshots``
            (a list) every so many steps.

        Returns
        -------
        History
        """
        if history is None:
            history = History()
        if not len(history):
            history.record(self, st, callback(self, st) if callback else None)
        if snapshots is not None and not snapshots:
            snapshots.append(self.snapshot(st))
        done = 0
        while done < n_steps:
            chunk = min(output_every, n_steps - done)
            self.advance(st, chunk)
            done += chunk
            history.record(self, st, callback(self, st) if callback else None)
            if snapshots is not None and snapshot_every and st.step % snapshot_every == 0:
                snapshots.append(self.snapshot(st))
        return history

    # -- model-order views (for outputs) -------------------------------------------
    def cohesive_in_model_order(self, values: np.ndarray) -> np.ndarray:
        """Map an array over the solver's cohesive order back to the model's order."""
        out = np.empty_like(values)
        out[self.coh_order] = values
        return out

    def triangles_in_model_order(self, values: np.ndarray) -> np.ndarray:
        out = np.empty_like(values)
        out[self.tri_order] = values
        return out

    def stress(self, st: State) -> np.ndarray:
        """Cauchy stress ``[s_xx, s_yy, s_xy, s_zz]`` (MPa) per triangle, model order."""
        s, _, _ = bk.element_stress(st.x, self.bulk.triangles, self.bulk.grad,
                                    self.bulk.material_id, self.bulk.lame)
        return self.triangles_in_model_order(s)

    def snapshot(self, st: State) -> dict:
        """Copy of the state for output, arrays in the model's element order."""
        return {
            "time": st.time,
            "step": st.step,
            "x": st.x.copy(),
            "v": self.velocity(st),
            "damage": self.cohesive_in_model_order(st.damage.max(axis=1) if st.damage.size
                                                   else np.zeros(0)),
            "deleted": self.cohesive_in_model_order(st.deleted.copy()),
            "stress": self.stress(st),
        }

