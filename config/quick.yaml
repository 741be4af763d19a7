# Quick profile: the whole workflow (meshes, runs, datasets, every figure rule, claims, report,
# one convergence variant) in a few minutes; tests/test_workflow_quick.py runs it end to end:
#   snakemake --cores 2 --configfile config/quick.yaml
# Snakemake merges this file over config/config.yaml (blocks key by key, lists replaced), so it
# repeats every block it changes. Same schema as config.yaml.
#
# What is shortened, and why it still exercises every stage:
# - the particles start 40 mm ahead (not 55) and the wheel travels 50 mm (not 110): the wheel
#   still meets the particles from rest (a 1 mm particle clears the wheel at 40 mm: 40^2 / 2R =
#   1.6 mm), crushes them and rolls 8 mm past; the slip ratio is kept (slip_reference_travel);
# - the rail is shorter, with the fine 0.1 mm stretch only where the fragments go (32-62 mm);
#   a 0.2 mm rail surface makes the braking runs unstable (energy error past its limit);
# - three small cases: 0.71 mm under traction and braking (Figs. 4-6, 12) and "case2" as two
#   0.71 mm particles under braking (Figs. 10, 11); "case1", one 0.71 mm particle under
#   traction, is the same model as the 0.71 mm traction case: run once, two run files;
# - both bodies 9 times as dense (one uniform factor per body, `simulation.mass_factor`; the paper
#   config keeps physical masses, three times the steps): the quick build checks the workflow,
#   not the physics. Element-wise mass scaling (`mass_scaling_dt` 2e-8 s, particle x3.70
#   unevenly) blew up the faithful contact at 26 mm (a node at 6.4e5 mm/s, docs/contact.md); the
#   uniform factor runs the 0.71 mm traction case to 50 mm with an energy error of 0.018 (peak mu
#   0.198; physical masses: 0.016, 0.200) and the two-particle braking case with 0.009;
# - the convergence study reruns the 0.71 mm traction case once, with 5 % fragment-pair
#   damping (the base's steps); the other variants are off (null);
# - no braking spread runs (spread.cases empty): the claims say "spread not measured".
materials:
  rail: {E: 210000.0, nu: 0.3, density: 7.8e-09}
  particle: {E: 63000.0, nu: 0.22, density: 2.5e-09}
cohesive: {k_n: 63000.0, k_s: 31500.0, N_max: 25.0, S_max: 12.0, G_n: 0.1, G_s: 0.2,
  eta: 2.0}
wheel: {radius: 500.0, load: 60000.0, travel: 50.0, slip_rotation: 0.242,
  slip_reference_travel: 110.0}
rail: {depth: 50.0, x_min: -30.0, x_max: 85.0, fine_x_min: 32.0, fine_x_max: 62.0,
  fine_size: 0.1, surface_size: 1.0, depth_size: 8.0, grading_distance: 15.0}
particles: {start: 40.0, initial_gap: 0.0, row_gap: 1.0}
mesh: {element_size: 0.1, algorithm: 6, boundary_seed_factor: 1.15}
friction: {particle: 0.5, wheel_rail: 0.0}
simulation: {mass_factor: {particle: 9.0, rail: 9.0}}
analysis: {animations: [size_0.71mm_traction, size_0.71mm_braking]}
convergence:
  cases: [size_0.71mm_traction]
  variants:
    penalty_half: null
    penalty_double: null
    half_increment: null
    half_speed: null
    fine_rail: null
    pickup_half: null
    pickup_double: null
    single_rate: null
    one_master: null
    damping_5pct: {simulation.contact_damping: 0.05}  # the base's steps
spread:
  cases: []  # no spread runs: the quick build checks the workflow, not the braking spread
cases:
- study: size
  label: 0.71mm
  operation: traction
  particle: {diameter: 0.71}
- study: size
  label: 0.71mm
  operation: braking
  particle: {diameter: 0.71}
- study: number
  label: case1
  operation: traction
  particle: {diameter: 0.71}
  count: 1
- study: number
  label: case2
  operation: braking
  particle: {diameter: 0.71}
  count: 2
