# sandrepro: every parameter of Zhang, Nadimi & Lewis (Wear 2024, 205232) and its case list.
# Units: mm, N, MPa, tonne, s (Abaqus-consistent). Validated against
# workflow/schemas/config.schema.yaml; see docs/config.md for each open choice.

materials:
  rail:      {E: 210000.0, nu: 0.30, density: 7.8e-9}    # Table 2: steel
  particle:  {E: 63000.0,  nu: 0.22, density: 2.5e-9}    # Table 2: quartz

cohesive:                     # Table 2: cohesive interface elements (COH2D4)
  k_n: 63000.0                # N/mm^3
  k_s: 31500.0                # N/mm^3
  N_max: 25.0                 # MPa, normal strength
  S_max: 12.0                 # MPa, shear strength
  G_n: 0.1                    # N/mm, mode I fracture energy
  G_s: 0.2                    # N/mm, mode II fracture energy
  eta: 2.0                    # Benzeggagh-Kenane exponent

wheel:
  radius: 500.0               # mm, derived: 0.242 rad = 1.1 * 110 mm / R
  load: 60000.0               # N per mm thickness (60 kN, plane strain, 1 mm)
  travel: 110.0               # mm of wheel-centre travel
  slip_rotation: 0.242        # rad over the travel under traction (10 % slip)
  slip_reference_travel: 110.0  # mm over which slip_rotation turns (kept when a run is shorter)

rail:
  depth: 50.0                 # mm, encastre bottom
  x_min: -60.0                # mm, rail start (wheel's initial contact point at x = 0)
  x_max: 180.0                # mm, rail end: contact patch (+-13 mm) stays on the rail
  fine_x_min: 45.0            # mm, start of the stretch that fragments can reach
  fine_x_max: 130.0           # mm, end of that stretch
  fine_size: 0.1              # mm, surface size on the fine stretch
  surface_size: 1.0           # mm, surface size elsewhere
  depth_size: 4.0             # mm, size at depth
  grading_distance: 15.0      # mm, depth over which the size grows to depth_size

particles:
  start: 55.0                 # mm, first particle centre ahead of the initial contact point
  initial_gap: 0.0            # mm between particle bottom and rail top
  row_gap: 1.0                # mm, surface-to-surface gap of multi-particle rows (Fig. 9 not in text)

mesh:
  element_size: 0.1           # mm, every particle
  algorithm: 6                # gmsh Frontal-Delaunay
  boundary_seed_factor: 1.15  # boundary spacing / element size (calibrated to Table 3)

simulation:                   # open choices of the explicit run (docs/wheel_rail.md)
  wheel_speed: 20000.0        # mm/s (20 m/s)
  accel_time: 1.0e-4          # s, smooth speed ramp at the start of rolling
  wheel_mass: 1.0e-4          # t, reference-point mass for the free vertical motion
  preload_time: 3.0e-4        # s, load on and settle before rolling
  load_ramp_time: 1.5e-4      # s
  preload_damping: 1.0e+5     # 1/s, mass-proportional damping during the preload only
  mass_factor: {particle: 1.0, rail: 1.0}  # uniform density factor per body (1: physical masses)
  mass_scaling_dt: null       # s, target increment of fixed element-wise mass scaling (null: none)
  safety: 0.8                 # on the stable increment
  bulk_viscosity: [0.06, 1.2] # Abaqus defaults (linear, quadratic)
  contact_penalty_scale: 1.0  # every pair: k_i = scale * m_i (2 / dt_i)^2, dt_i the node's element increment
  contact_springs_per_node: 3.0  # contact springs a node carries at once (stable-increment estimate; two masters and the wheel)
  contact_damping: 0.0        # fragment-pair normal damping, fraction of critical (wheel-rail: none)
  contact_capture: 0.05       # mm, deepest penetration a node-segment pair is taken at
  contact_pickup_depth: 0.001 # mm, a penetration jump past this is a force-free offset (null: never; docs/contact.md)
  contact_masters_per_node: 2 # faces a node may press at once (2: squeezed between two bodies, held by both; docs/contact.md)
  contact_free_sides: false   # contact rule 6: not across a free face of the face's triangle (an experiment, off; docs/contact.md)
  contact_skin: 0.02          # mm, Verlet skin of the contact search
  subcycling_levels: 4        # rail nodes step at up to 2^4 increments where their triangles allow (0: off; docs/solver.md, docs/performance.md)
  output_interval: 0.25       # mm of travel between history rows
  snapshot_interval: 5.0      # mm of travel between snapshots

outputs:                      # beside the run file and in its log (docs/run_output.md)
  paraview: true              # OUT.pvd + OUT_vtu/frame_NNNN.vtu, one frame per snapshot
  progress_interval: 5.0      # mm of travel between progress lines when the bar is off (null: none)

robustness:                   # checkpoints, failure checks, resource guard (docs/robustness.md)
  checkpoint: true            # write <output>.ckpt.npz and resume from it
  checkpoint_interval_steps: null   # time steps between checkpoints (null: by minutes only)
  checkpoint_interval_minutes: 2.0  # wall-clock minutes between checkpoints
  checkpoint_dir: null        # null: beside the output
  energy_error_limit: 0.25    # stop past this relative energy balance error (docs/wheel_rail.md: braking runs reach 0.05)
  penetration_limit: 0.1      # mm, stop past this contact penetration (one particle element)
  wall_time_limit_minutes: 240.0  # warn before a longer run (the SLURM runtime of rule simulate)
  memory_limit_mb: null       # warn before a run needing more (null: 80 % of the machine's)
  throughput: 2.0e+7          # element updates/s for the estimate (paper case 11,563 x 1,880)

friction:
  particle: 0.5               # wheel-fragment, fragment-rail, fragment-fragment
  wheel_rail: 0.0             # frictionless

analysis:                     # the report (docs/analysis.md); no run reads this block
  animations: [size_2.00mm_traction, size_2.00mm_braking]  # shown beside their adhesion curves

spread:                       # braking spread (report, "Braking spread"; claims 3, 6, 8)
  # Every braking case a claim compares (claim 3: size, claim 6: shape, claim 8: number), one
  # per model: shape_1to1_braking is the model of size_1.00mm_braking and number_case1_braking
  # that of size_2.00mm_braking, and they share its spread. Cost: 9 cases x 3 shifts = 27 runs
  # of about 40 min each on one core with physical masses (about 18 h of CPU, 9 h on 2 cores).
  cases: [size_0.71mm_braking, size_1.00mm_braking, size_2.00mm_braking, size_2.80mm_braking,
          shape_2to1_braking, shape_3to1_braking, shape_4to1_braking,
          number_case2_braking, number_case3_braking]
  shifts_mm: [0.01, -0.01, 0.02]  # mm, particles.start of each copy = start + shift

convergence:                  # cases rerun with numerical choices changed (report, "Convergence")
  cases: [size_0.71mm_traction, size_0.71mm_braking, size_2.00mm_traction, size_2.00mm_braking]
  tolerance: 0.05             # a measure within 5 % of the base run counts as converged
  variants:                   # name: {config key: value}, as `sandrepro run --set`; null: off
    penalty_half: {simulation.contact_penalty_scale: 0.5}   # every contact penalty x0.5
    penalty_double: {simulation.contact_penalty_scale: 2.0} # x2 (the increment shrinks with it)
    half_increment: {simulation.safety: 0.4}                # the time increment x0.5
    half_speed: {simulation.wheel_speed: 10000.0}           # the wheel speed x0.5
    fine_rail: {rail.fine_size: 0.05}                       # the rail's fine surface at 0.05 mm
    damping_5pct: {simulation.contact_damping: 0.05}        # fragment-pair damping 5 % (base: 0)
    pickup_half: {simulation.contact_pickup_depth: 0.0005}  # the pick-up offset device at 0.0005 mm (base 0.001)
    pickup_double: {simulation.contact_pickup_depth: 0.002} # ... and at 0.002 mm
    single_rate: {simulation.subcycling_levels: 0}          # every rail node at every increment (base: subcycled to level 4)
    one_master: {simulation.contact_masters_per_node: 1}    # one master per node, the model before session 19 (base: two)

cases:
  - {study: size, label: 0.71mm, operation: traction, particle: {diameter: 0.71}}
  - {study: size, label: 1.00mm, operation: traction, particle: {diameter: 1.00}}
  - {study: size, label: 2.00mm, operation: traction, particle: {diameter: 2.00}}
  - {study: size, label: 0.71mm, operation: braking, particle: {diameter: 0.71}}
  - {study: size, label: 1.00mm, operation: braking, particle: {diameter: 1.00}}
  - {study: size, label: 2.00mm, operation: braking, particle: {diameter: 2.00}}
  - {study: size, label: 2.80mm, operation: braking, particle: {diameter: 2.80}}
  - {study: shape, label: 1to1, operation: traction, particle: {axes: [1.00, 1.00]}}
  - {study: shape, label: 2to1, operation: traction, particle: {axes: [1.36, 0.68]}}
  - {study: shape, label: 3to1, operation: traction, particle: {axes: [1.80, 0.60]}}
  - {study: shape, label: 4to1, operation: traction, particle: {axes: [2.00, 0.50]}}
  - {study: shape, label: 1to1, operation: braking, particle: {axes: [1.00, 1.00]}}
  - {study: shape, label: 2to1, operation: braking, particle: {axes: [1.36, 0.68]}}
  - {study: shape, label: 3to1, operation: braking, particle: {axes: [1.80, 0.60]}}
  - {study: shape, label: 4to1, operation: braking, particle: {axes: [2.00, 0.50]}}
  - {study: number, label: case1, operation: traction, particle: {diameter: 2.00}, count: 1}
  - {study: number, label: case2, operation: traction, particle: {diameter: 1.00}, count: 4}
  - {study: number, label: case3, operation: traction, particle: {diameter: 0.71}, count: 8}
  - {study: number, label: case1, operation: braking, particle: {diameter: 2.00}, count: 1}
  - {study: number, label: case2, operation: braking, particle: {diameter: 1.00}, count: 4}
  - {study: number, label: case3, operation: braking, particle: {diameter: 0.71}, count: 8}
