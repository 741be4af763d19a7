r"""The paper's wheel-rail model: rigid wheel, deformable rail, cohesive particle, contact.

Units: mm, N, MPa, t, s; energy mJ. Plane strain, thickness 1 mm. The rail top is
y = 0, the wheel's initial contact point x = 0, the wheel moves towards +x.

The subpackage owns the set-up of one case (:mod:`.setup`), what a run records
(:mod:`.observables`: :func:`~.observables.adhesion_enhancement` ``mu``), the Hertz check
(:mod:`.hertz`), fragment labels (:mod:`.fragment_labels`), the failure checks
(:mod:`.failure`) and the run loop (:mod:`.run_loop`). The wheel's step and its contact
run inside the one integrator (:mod:`sandrepro.solver.integrator`,
:mod:`sandrepro.solver.wheel_contact`).

Wheel (rigid analytic circle, radius R, reference point at its centre)
----------------------------------------------------------------------
* x prescribed: at rest through the preload, then ``x_c = v D(t - t_pre)`` with the
  smooth-step integral ``D`` (speed ramp over ``accel_time``);
* rotation prescribed: traction ``theta = -slip_factor * s / R`` with
  ``slip_factor = slip_rotation R / slip_reference_travel`` (1.1 for the paper's
  0.242 rad over 110 mm: the rim turns 10 % faster than rolling; a shorter run keeps
  the ratio); braking ``theta = 0``;
* y free: ``m_w a_y = F_y(contact) - N(t)`` with the load ``N`` ramped on (smooth
  step over ``load_ramp_time``) during the preload.

Preload
-------
Before the wheel moves, the load is brought on and the wheel-rail pair settles under
mass-proportional damping ``f -= alpha m v`` (dynamic relaxation, ``preload_damping``
= alpha, 1/s) applied to every node and to the wheel, for ``preload_time`` s. The
damping is off once the wheel rolls. The particle sits 55 mm ahead, out of reach.

Contact (:mod:`sandrepro.contact`)
----------------------------------
* wheel - rail top nodes: frictionless penalty; wheel - particle nodes: Coulomb mu;
* node-to-segment (two-pass) between particle and rail and among fragments, with the
  faces of deleted cohesive elements switched on as they appear; a node holds up to
  ``contact_masters_per_node`` (2) masters, so a node squeezed between two bodies is held
  by both;
* one penalty rule for every pair (wheel, rail, fragments), ``k_i = s m_i (2 / dt_i)^2``
  (N/mm) with ``m_i`` the node's physical mass, ``dt_i`` the stable increment of its
  stiffest triangle and ``s = contact_penalty_scale`` (1): about ``E t`` per node; a pair
  takes at most the master nodes' penalty (``setup.contact_penalties``, docs/contact.md);
  the increment allows ``contact_springs_per_node`` such springs per node; stick
  stiffness ``kt = k``;
* force-free offsets only where a face first appears (a cohesive element deleted under
  compression) and on pick-ups deeper than ``contact_pickup_depth`` (0.001 mm).

Results
-------
``F_x, F_y, M_z``: the contact force and moment on the wheel (what the reference
point's reaction carries). ``mu = s_op F_x / N`` with ``s_op = +1`` in traction (the
force drives the wheel on) and ``-1`` in braking (it holds the wheel back).
"""

from sandrepro.wheel_rail.failure import (
    EnergyBalanceFailure,
    InvertedElement,
    NonFiniteState,
    RunawayPenetration,
    RunFailure,
    RunInterrupted,
    robustness_options,
)
from sandrepro.wheel_rail.fragment_labels import fragments
from sandrepro.wheel_rail.hertz import fit_hertz_profile, hertz_line_contact
from sandrepro.wheel_rail.observables import adhesion_enhancement, energies
from sandrepro.wheel_rail.run_loop import (
    MAX_PRELOAD_EXTENSIONS,
    RunResult,
    advance,
    estimate_resources,
    finish_checkpoint,
    run,
    settle_preload,
)
from sandrepro.wheel_rail.setup import WheelRailSetup, build, initial_wheel_state

__all__ = [
    "EnergyBalanceFailure", "InvertedElement", "MAX_PRELOAD_EXTENSIONS", "NonFiniteState",
    "RunFailure", "RunInterrupted", "RunResult", "RunawayPenetration", "WheelRailSetup",
    "adhesion_enhancement", "advance", "build", "energies", "estimate_resources",
    "finish_checkpoint", "fit_hertz_profile", "fragments", "hertz_line_contact",
    "initial_wheel_state", "robustness_options", "run", "settle_preload",
]
