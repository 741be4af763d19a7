r"""Verification of Coulomb friction in the node-to-segment contact: a block sliding on a rail.

``sliding-friction``
    An elastic quartz block (plane strain CPE3, no cohesive elements) is pressed onto an
    elastic steel rail block (encastre bottom) by a uniform pressure on its top, then
    dragged along the rail: the rows of block nodes above the bottom one are held by a
    rigid carriage (x velocity prescribed, y free), so the bottom row of elements shears
    and its nodes slide; the carriage also takes the overturning moment of the friction
    (a block dragged by its top row alone pivots about its leading corner, which digs into
    the rail, and the measured ratio was 0.85 at mu = 0.5). Both bodies are deformable and
    touch through the project's two-pass node-to-segment penalty contact with
    elastic-stick Coulomb friction (:func:`sandrepro.contact.segment_contact_step`),
    advanced by the integrator the wheel-rail runs use (:mod:`sandrepro.solver.integrator`,
    its contact step without a wheel; carriage and load ramped by the model). While it
    slides steadily (after a start-up window) the time-averaged contact force on the
    block gives

    * ``F_t / F_n = mu`` (2 %): the tangential over the normal contact force;
    * ``F_n = p w t`` (2 %): the normal contact force equals the applied load;
    * the block really slides: the slip over the window is at least ``min_slip_ratio``
      times the elastic stick slip ``mu * max penetration`` (the slip at which a node's
      stick spring, ``k_t = k_n``, reaches ``mu f_n``);
    * the friction dissipation of the window equals ``F_t`` times the distance slid (2 %).

    ``mu`` is the coefficient put in the contact; ``reference_mu`` (default ``mu``) the one
    the ratio is checked against, so a run with ``reference_mu != mu`` must fail.

    Mass-proportional damping of the motion *relative to steady sliding* (rail at rest,
    block with the carriage) acts throughout: it is zero in the steady state and does
    not enter the contact forces. Without it (``damping=0``) a friction-induced vibration
    grows after the drag starts (the normal force swings by +-20 % at the block's bounce
    period, about 40 steps, the rail top nodes swing at +-2 m/s in x), the contact nodes
    stick for part of each cycle and the ratio reads 0.46 at mu = 0.5.

Units: mm, N, MPa, t, s; energy mJ. Plane strain, thickness 1 mm (forces per mm).
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np

from sandrepro import contact as ct
from sandrepro.solver import watch
from sandrepro.solver.amplitude import smooth_step
from sandrepro.solver.integrator import WheelStep
from sandrepro.solver.model import Model
from sandrepro.solver.solver import DEFAULT_SAFETY, Solver, spring_stable_dt
from sandrepro.solver.wheel_contact import (
    W_FRICTION,
    W_MAXPEN,
    W_SIZE,
    WheelParams,
    refresh_surfaces,
)
from sandrepro.verify import check, register, result

QUARTZ = (63000.0, 0.22, 2.5e-9)  # E (MPa), nu, rho (t/mm^3)
STEEL = (210000.0, 0.30, 7.8e-9)


def grid_mesh(x0: float, x1: float, y0: float, y1: float, nx: int, ny: int,
              offset: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Structured mesh of ``[x0, x1] x [y0, y1]`` (mm): ``nx x ny`` quads, two triangles each.

    The diagonals alternate from quad to quad (a "union jack" pattern), so the mesh has
    no preferred shear direction. Triangles counter-clockwise; node numbers start at
    ``offset``. Node ``(i, j)`` (column i, row j) is ``offset + j (nx + 1) + i``.
    """
    xs = np.linspace(x0, x1, nx + 1)
    ys = np.linspace(y0, y1, ny + 1)
    nodes = np.array([[x, y] for y in ys for x in xs])
    tri = []
    for j in range(ny):
        for i in range(nx):
            a = offset + j * (nx + 1) + i
            b, c, d = a + 1, a + nx + 2, a + nx + 1  # a b c d counter-clockwise
            if (i + j) % 2 == 0:
                tri += [(a, b, c), (a, c, d)]
            else:
                tri += [(a, b, d), (b, c, d)]
    return nodes, np.array(tri, np.int64)


def _block_segments(nx: int, ny: int, offset: int, triangles: np.ndarray) -> ct.Segments:
    """Outer boundary of a :func:`grid_mesh` block, counter-clockwise (solid on the left).

    The exclusion row of each segment is ``(a, b, c)`` with ``c`` the opposite vertex of
    the triangle that owns the edge.
    """
    def nid(i, j):
        return offset + j * (nx + 1) + i

    ring = ([nid(i, 0) for i in range(nx)] + [nid(nx, j) for j in range(ny)]
            + [nid(i, ny) for i in range(nx, 0, -1)] + [nid(0, j) for j in range(ny, 0, -1)])
    edges = np.array([(ring[k], ring[(k + 1) % len(ring)]) for k in range(len(ring))], np.int64)
    excl = np.empty((edges.shape[0], 3), np.int64)
    for k, (a, b) in enumerate(edges):
        owner = [t for t in triangles if a in t and b in t]
        excl[k] = (a, b, int(sum(owner[0]) - a - b))
    n = edges.shape[0]
    return ct.Segments(edges, excl, np.full(n, ct.CLASS_PARTICLE, np.int64),
                       -np.ones(n, np.int64))


#: The meshes of the case: rail nodes first, then the block's; node sets of the block
#: (all, top row, bottom row, the carriage's), the rail's top row, constraints.
BlockOnRail = namedtuple(
    "BlockOnRail",
    "nodes triangles material_id n_rail_nodes nbx nby block_triangles block top bottom "
    "rail_top held fixed prescribed",
)


def _block_on_rail(block_width, block_height, size, rail_width, rail_height,
                   rail_size) -> BlockOnRail:
    """The quartz block on the steel block (mm): meshes, node sets, constraints."""
    nrx = max(2, int(round(rail_width / rail_size)))
    nry = max(1, int(round(rail_height / rail_size)))
    # shifted by a third of an element so that no rail node sits under a block node
    shift = rail_width / nrx / 3.0
    rail_x, rail_t = grid_mesh(-0.5 * rail_width + shift, 0.5 * rail_width + shift,
                               -rail_height, 0.0, nrx, nry)
    nr = rail_x.shape[0]
    nbx = max(1, int(round(block_width / size)))
    nby = max(1, int(round(block_height / size)))
    blk_x, blk_t = grid_mesh(-0.5 * block_width, 0.5 * block_width, 0.0, block_height, nbx, nby,
                             offset=nr)
    nodes = np.vstack([rail_x, blk_x])
    tri = np.vstack([rail_t, blk_t])
    n = nodes.shape[0]
    mat_id = np.concatenate([np.zeros(rail_t.shape[0], np.int64),
                             np.ones(blk_t.shape[0], np.int64)])
    blk = np.arange(nr, n)
    top = nr + nby * (nbx + 1) + np.arange(nbx + 1)
    bottom = nr + np.arange(nbx + 1)
    rail_top = nry * (nrx + 1) + np.arange(nrx + 1)  # rail's top row, left to right
    fixed = np.zeros((n, 2), bool)
    fixed[np.arange(nrx + 1)] = True  # encastre bottom
    # the rows above the bottom one are held by a rigid carriage: x prescribed, y free,
    # so the block can neither tip about its leading corner nor dig it in
    held = top if nby == 1 else nr + np.arange(nbx + 1, (nbx + 1) * (nby + 1))
    prescribed = np.zeros((n, 2), bool)
    prescribed[held, 0] = True
    return BlockOnRail(nodes, tri, mat_id, nr, nbx, nby, blk_t, blk, top, bottom, rail_top,
                       held, fixed, prescribed)


def _block_model(g: BlockOnRail, pressure, block_width, drag_speed, load_time, t_pre,
                 accel_time) -> tuple[Model, np.ndarray]:
    """The model: steel and quartz, the carriage's drag ramped on after ``t_pre`` (s), the
    pressure (MPa) on the block's top edges lumped (half an edge at the ends), ramped over
    ``load_time`` (s). Returns it and the top nodes' loads (N)."""
    n = g.nodes.shape[0]
    dx_b = block_width / g.nbx
    load_y = np.full(g.top.size, -pressure * dx_b)
    load_y[[0, -1]] *= 0.5
    drag = np.zeros((n, 2))
    drag[g.held, 0] = drag_speed
    load = np.zeros((n, 2))
    load[g.top, 1] = load_y
    model = Model(g.nodes, g.triangles, np.array([STEEL, QUARTZ]), material_id=g.material_id,
                  fixed=g.fixed, prescribed=g.prescribed, prescribed_velocity=drag,
                  ramp_time=accel_time, ramp_start=t_pre, external_force=load,
                  load_ramp_time=load_time)
    return model, load_y


def _block_contact(nodes, seg, node_class, mu, penalty, capture, ext_tol, skin) -> tuple:
    """:data:`~sandrepro.contact.setup.ContactData` of the block on the rail.

    Node-to-segment penalty ``penalty * l_trib`` (N/mm), stick stiffness the same,
    no contact damping; no wheel (its candidate list is empty) and no cohesive elements.
    """
    n = nodes.shape[0]
    cd = ct.contact_data(
        node_class=node_class, segments=seg, contact_on=np.array([[False, True], [True, False]]),
        mu_matrix=np.array([[0.0, mu], [mu, 0.0]]), capture=capture, ext_tol=ext_tol, skin=skin,
        coef_seg=np.full(n, float(penalty)),
    )
    refresh_surfaces(nodes, np.zeros((0, 4), np.int64), np.zeros(0, np.bool_), cd)
    return cd


def _drag(sv, st, cd, n_steps, t_meas, damping, g: BlockOnRail, load_time, load_total):
    """Step the block through the integrator; sum the contact force over the window.

    The contact force on the block is the sum of its nodal forces less the applied
    load (its elements' internal forces sum to zero); the friction dissipation and the
    penetration of each step are read from the wheel-state slots the contact step
    fills. Returns ``[-F_x dt, F_y dt, friction dissipation, window time]`` summed over
    the window, the positions (bottom row, rail top) at its start, the largest
    penetration and the largest one in the window (mm).
    """
    x, v, f = st.x, st.v, st.f
    blk, held, bottom, rail_top = g.block, g.held, g.bottom, g.rail_top
    mass = sv.mass
    free = sv.bulk.inv_mass > 0.0
    v_rel = np.zeros_like(v)
    ws = np.zeros(W_SIZE)
    idle = WheelParams(radius=1.0, mass=1.0, load=0.0, load_ramp_time=0.0, preload_time=-1.0,
                       accel_time=0.0, speed=0.0, slip_factor=0.0, damping=0.0)
    wheel = WheelStep(ws, idle, cd, np.inf, watch.new(np.ones(sv.model.n_triangles)))
    sums = np.zeros(4)
    max_pen = pen_meas = 0.0
    x_start = None
    for _ in range(n_steps):
        friction0 = ws[W_FRICTION]
        ws[W_MAXPEN] = 0.0
        _, _, wheel = sv.advance(st, 1, wheel)
        t1 = st.time
        pen = ws[W_MAXPEN]
        fc_x = f[blk, 0].sum()
        fc_y = f[blk, 1].sum() - smooth_step(t1, load_time)[0] * load_total
        if damping > 0.0:
            # damping of the motion relative to steady sliding (rail at rest, block
            # with the carriage): zero in the steady state, it only takes out vibration
            v_rel[:] = v
            v_rel[blk, 0] -= v[held[0], 0]
            f[free] -= damping * (mass[:, None] * v_rel)[free]
        max_pen = max(max_pen, pen)
        if t1 > t_meas:
            if x_start is None:
                x_start = (x[bottom, 0].mean(), x[rail_top, 0].mean())
            sums += (-fc_x * sv.dt, fc_y * sv.dt, ws[W_FRICTION] - friction0, sv.dt)
            pen_meas = max(pen_meas, pen)
    return sums, x_start, max_pen, pen_meas


@register("sliding-friction")
def sliding_friction(mu: float = 0.5, reference_mu: float | None = None,
                     pressure: float = 200.0, drag_speed: float = 2000.0,
                     block_width: float = 0.4, block_height: float = 0.2, size: float = 0.1,
                     rail_width: float = 1.2, rail_height: float = 0.3, rail_size: float = 0.15,
                     penalty: float = 63000.0, capture: float = 0.03, skin: float = 0.02,
                     ext_tol: float = 0.025, load_time: float = 2.0e-6,
                     hold_time: float = 1.0e-6, damping: float = 1.0e7,
                     accel_time: float = 2.0e-6, startup: float = 3.0e-6,
                     window: float = 2.0e-5, tolerance: float = 0.02,
                     min_slip_ratio: float = 10.0) -> dict:
    """Quartz block pressed on a steel rail block and dragged: ``F_t / F_n = mu``.

    Parameters
    ----------
    mu : friction coefficient in the contact (the paper's particle friction, 0.5).
    reference_mu : coefficient the measured ratio is checked against (default ``mu``).
    pressure : MPa, uniform pressure on the block's top.
    drag_speed : mm/s, horizontal speed of the carriage that holds the block's nodes above
        its bottom row (2 m/s: the slip speed of the paper's 10 % slip at 20 m/s).
    block_width, block_height, size : mm, the quartz block and its element size.
    rail_width, rail_height, rail_size : mm, the steel block under it (bottom fixed); its
        top is y = 0, the block starts centred on it.
    penalty : N/mm^3, node-to-segment pressure penalty (the node's stiffness is
        ``penalty * l_trib``; the wheel-rail model's default is the cohesive ``k_n``);
        the stick stiffness equals it.
    capture, skin, ext_tol : mm, contact capture depth, Verlet skin and extent tolerance
        (the wheel-rail model's skin; its capture is 0.05 mm, for crushed fragments).
    load_time, hold_time : s, smooth-step load ramp, then hold before the drag.
    damping : 1/s, mass-proportional damping of the velocity relative to steady sliding
        (block nodes: minus the carriage's x velocity; rail nodes: their velocity), on
        every free dof for the whole run (about 0.3 of critical for the block's bounce on
        the contact springs).
    accel_time : s, smooth-step ramp of the drag speed after the hold.
    startup : s after the ramp before the measurement window (stick, then steady sliding).
    window : s, measurement window.
    tolerance : relative tolerance of the ratio, the load and the dissipation.
    min_slip_ratio : slip over the window / elastic stick slip required to count as sliding.
    """
    mu = float(mu)
    reference_mu = mu if reference_mu is None else float(reference_mu)
    g = _block_on_rail(block_width, block_height, size, rail_width, rail_height, rail_size)
    t_pre = load_time + hold_time
    model, load_y = _block_model(g, pressure, block_width, drag_speed, load_time, t_pre,
                                 accel_time)
    applied = pressure * block_width  # N (per mm of thickness)
    # ---- contact: rail top (class 0) and the block's outline (class 1), two-pass
    seg = ct.Segments.concatenate([
        ct.rail_segments(np.stack([g.rail_top[1:], g.rail_top[:-1]], 1), 0),
        _block_segments(g.nbx, g.nby, g.n_rail_nodes, g.block_triangles),
    ])
    node_class = np.zeros(g.nodes.shape[0], np.int64)
    node_class[g.block] = ct.CLASS_PARTICLE
    cd = _block_contact(g.nodes, seg, node_class, mu, penalty, capture, ext_tol, skin)
    # ---- increment: bulk and contact springs (a node may carry up to three) in square
    probe = Solver(model)
    sel = cd.k_seg > 0
    dt_c = float(np.min(spring_stable_dt(probe.mass[sel], 3.0 * cd.k_seg[sel])))
    dt = DEFAULT_SAFETY / math.sqrt(probe.dt_stable ** -2 + dt_c ** -2)
    sv = Solver(model, dt=dt)
    st = sv.initial_state()
    t_meas = t_pre + accel_time + startup
    n_steps = int(math.ceil((t_meas + window) / dt))
    sums, x_start, max_pen, pen_meas = _drag(sv, st, cd, n_steps, t_meas, damping, g,
                                             load_time, load_y.sum())
    x = st.x
    if not np.isfinite(x).all():
        raise FloatingPointError("sliding-friction: non-finite state")
    f_t = sums[0] / sums[3]
    f_n = sums[1] / sums[3]
    slid = (x[g.bottom, 0].mean() - x_start[0]) - (x[g.rail_top, 0].mean() - x_start[1])
    stick_slip = mu * pen_meas
    slip_ratio = slid / stick_slip if stick_slip > 0 else float("inf")
    ratio = f_t / f_n
    checks = [
        check("F_t / F_n while sliding", ratio, reference_mu, tolerance),
        check("normal contact force F_n (N)", f_n, applied, tolerance),
        check(f"slip / elastic stick slip (>= {min_slip_ratio:g}): shortfall",
              max(0.0, min_slip_ratio - slip_ratio), 0.0, 0.0, absolute=True),
        check("friction dissipation (mJ) vs F_t x distance slid", sums[2], f_t * slid,
              tolerance),
    ]
    return result("sliding-friction", checks, mu=mu, reference_mu=reference_mu,
                  friction_ratio=ratio, tangential_force_N=f_t, normal_force_N=f_n,
                  applied_load_N=applied, slip_mm=slid, stick_slip_mm=stick_slip,
                  slip_ratio=slip_ratio, max_penetration_mm=max_pen, dt_s=dt,
                  steps=n_steps, n_triangles=int(g.triangles.shape[0]))
