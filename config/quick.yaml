# Quick config for smoke runs: two single-particle cases and one multi-particle case,
# a coarser rail. Same schema as config.yaml.
materials:
  rail: {E: 210000.0, nu: 0.3, density: 7.8e-09}
  particle: {E: 63000.0, nu: 0.22, density: 2.5e-09}
cohesive: {k_n: 63000.0, k_s: 31500.0, N_max: 25.0, S_max: 12.0, G_n: 0.1, G_s: 0.2,
  eta: 2.0}
wheel: {radius: 500.0, load: 60000.0, travel: 110.0, slip_rotation: 0.242}
rail: {depth: 50.0, x_min: -40.0, x_max: 140.0, fine_x_min: 45.0, fine_x_max: 130.0,
  fine_size: 0.2, surface_size: 2.0, depth_size: 8.0, grading_distance: 15.0}
particles: {start: 55.0, initial_gap: 0.0, row_gap: 1.0}
mesh: {element_size: 0.1, algorithm: 6, boundary_seed_factor: 1.15}
friction: {particle: 0.5, wheel_rail: 0.0}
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
  label: case2
  operation: braking
  particle: {diameter: 1.0}
  count: 4
