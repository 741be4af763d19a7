$schema: "https://json-schema.org/draft/2020-12/schema"
title: sandrepro configuration
description: >
  Every parameter of the paper and the case list. Units: mm, N, MPa, tonne, s.
  The paper's own values are required; open choices have defaults filled in here.
type: object
additionalProperties: false
required: [materials, cohesive, wheel, rail, particles, friction, cases]

$defs:
  positive: {type: number, exclusiveMinimum: 0}
  material:
    type: object
    additionalProperties: false
    required: [E, nu, density]
    properties:
      E: {type: number, exclusiveMinimum: 0, description: "Young's modulus, MPa"}
      nu: {type: number, minimum: 0, exclusiveMaximum: 0.5, description: "Poisson's ratio"}
      density: {type: number, exclusiveMinimum: 0, description: "t/mm^3"}

properties:
  materials:
    type: object
    additionalProperties: false
    required: [rail, particle]
    properties:
      rail: {$ref: "#/$defs/material"}
      particle: {$ref: "#/$defs/material"}

  cohesive:
    type: object
    additionalProperties: false
    required: [k_n, k_s, N_max, S_max, G_n, G_s, eta]
    properties:
      k_n: {type: number, exclusiveMinimum: 0, description: "normal stiffness, N/mm^3"}
      k_s: {type: number, exclusiveMinimum: 0, description: "shear stiffness, N/mm^3"}
      N_max: {type: number, exclusiveMinimum: 0, description: "normal strength, MPa"}
      S_max: {type: number, exclusiveMinimum: 0, description: "shear strength, MPa"}
      G_n: {type: number, exclusiveMinimum: 0, description: "mode I fracture energy, N/mm"}
      G_s: {type: number, exclusiveMinimum: 0, description: "mode II fracture energy, N/mm"}
      eta: {type: number, exclusiveMinimum: 0, description: "Benzeggagh-Kenane exponent"}

  wheel:
    type: object
    additionalProperties: false
    required: [radius, load, travel, slip_rotation]
    properties:
      radius: {type: number, exclusiveMinimum: 0, description: "mm"}
      load: {type: number, exclusiveMinimum: 0, description: "N per mm thickness"}
      travel: {type: number, exclusiveMinimum: 0, description: "mm"}
      slip_rotation: {type: number, minimum: 0, description: "rad over slip_reference_travel (traction)"}
      slip_reference_travel: {type: number, exclusiveMinimum: 0, default: 110.0, description: "mm over which slip_rotation turns (the paper's travel); a shorter run keeps the same slip ratio"}

  rail:
    type: object
    additionalProperties: false
    required: [depth]
    properties:
      depth: {type: number, exclusiveMinimum: 0, description: "mm"}
      x_min: {type: number, default: -60.0, description: "mm"}
      x_max: {type: number, default: 180.0, description: "mm"}
      fine_x_min: {type: number, default: 45.0, description: "mm"}
      fine_x_max: {type: number, default: 130.0, description: "mm"}
      fine_size: {type: number, exclusiveMinimum: 0, default: 0.1, description: "mm"}
      surface_size: {type: number, exclusiveMinimum: 0, default: 1.0, description: "mm"}
      depth_size: {type: number, exclusiveMinimum: 0, default: 4.0, description: "mm"}
      grading_distance: {type: number, exclusiveMinimum: 0, default: 15.0, description: "mm"}

  particles:
    type: object
    additionalProperties: false
    required: [start]
    properties:
      start: {type: number, exclusiveMinimum: 0, description: "mm ahead of the initial contact point"}
      initial_gap: {type: number, minimum: 0, default: 0.0, description: "mm"}
      row_gap: {type: number, minimum: 0, default: 1.0, description: "mm, surface to surface"}

  mesh:
    type: object
    additionalProperties: false
    default: {}
    properties:
      element_size: {type: number, exclusiveMinimum: 0, default: 0.1, description: "mm"}
      algorithm: {type: integer, enum: [1, 2, 5, 6, 7, 8, 9], default: 6}
      boundary_seed_factor: {type: number, exclusiveMinimum: 0, default: 1.15}

  simulation:
    type: object
    additionalProperties: false
    default: {}
    description: open choices of the explicit wheel-rail run (docs/wheel_rail.md)
    properties:
      wheel_speed: {type: number, exclusiveMinimum: 0, default: 20000.0, description: "mm/s"}
      accel_time: {type: number, minimum: 0, default: 1.0e-4, description: "s, smooth speed ramp"}
      wheel_mass: {type: number, exclusiveMinimum: 0, default: 1.0e-4, description: "t"}
      preload_time: {type: number, exclusiveMinimum: 0, default: 3.0e-4, description: "s"}
      preload_tolerance: {type: number, exclusiveMinimum: 0, default: 2.0e-3, description: "settled when |F_y - N| / N is below it"}
      load_ramp_time: {type: number, minimum: 0, default: 1.5e-4, description: "s"}
      preload_damping: {type: number, minimum: 0, default: 1.0e+5, description: "1/s, mass-proportional, preload only"}
      mass_factor:
        type: object
        additionalProperties: false
        default: {}
        description: >
          uniform mass scaling, one density factor per body (1: physical masses); the added
          mass is reported in every run file (added_mass_particle, added_mass_rail)
        properties:
          particle: {type: number, minimum: 1, default: 1.0}
          rail: {type: number, minimum: 1, default: 1.0}
      mass_scaling_dt:
        type: [number, "null"]
        exclusiveMinimum: 0
        default: null
        description: "s, target increment of fixed (element-wise) mass scaling; null: physical masses"
      safety: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.8}
      bulk_viscosity:
        type: array
        items: {type: number, minimum: 0}
        minItems: 2
        maxItems: 2
        default: [0.06, 1.2]
      contact_penalty_scale: {type: number, exclusiveMinimum: 0, default: 1.0, description: "every contact pair: penalty k_i = scale * m_i * (2 / dt_i)^2 of the slave node's own stiffest element"}
      contact_springs_per_node: {type: number, minimum: 1, default: 3.0, description: "contact springs a node may carry at once, in the stable-increment estimate"}
      contact_damping: {type: number, minimum: 0, maximum: 1, default: 0.0, description: "normal contact damping of fragment pairs, fraction of critical (wheel-rail: none)"}
      contact_capture: {type: number, exclusiveMinimum: 0, default: 0.05, description: "mm"}
      contact_pickup_depth:
        type: [number, "null"]
        exclusiveMinimum: 0
        default: 0.001
        description: "mm: a node-to-segment penetration growing by more than this in one step is taken as a force-free offset (a numerical device; null: never)"
      contact_masters_per_node:
        type: integer
        enum: [1, 2]
        default: 2
        description: "faces a node-to-segment slave may press at once: 2, a node squeezed between two bodies is held by both (docs/contact.md); 1, the nearest only (the model before session 19)"
      contact_free_sides:
        type: boolean
        default: false
        description: "contact rule 6 (docs/contact.md): a node across a free face of a fragment face's triangle, beside that edge, does not press the face; off by default (session 20: it halves the pick-up work but moved the 0.71 mm traction peak by -18 % and the braking run stopped at 81.7 mm)"
      contact_skin: {type: number, exclusiveMinimum: 0, default: 0.02, description: "mm"}
      subcycling_levels:
        type: integer
        minimum: 0
        maximum: 7
        default: 0
        description: >
          multi-time-step integration of the rail: a rail triangle whose own stable increment
          (with the safety factor) is at least 2^l dt steps every 2^l increments, l up to this
          value (0: every triangle every step); triangles with a contact node stay at every
          step (docs/performance.md)
      output_interval: {type: number, exclusiveMinimum: 0, default: 0.25, description: "mm of travel"}
      snapshot_interval: {type: number, exclusiveMinimum: 0, default: 5.0, description: "mm of travel"}

  outputs:
    type: object
    additionalProperties: false
    default: {}
    description: >
      what `sandrepro run` writes beside its run file and to its log (docs/run_output.md);
      none of these changes the run file
    properties:
      paraview: {type: boolean, default: true, description: "write the ParaView time series OUT.pvd + OUT_vtu/ (one frame per snapshot)"}
      progress_interval: {type: [number, "null"], exclusiveMinimum: 0, default: 5.0, description: "mm of travel between progress lines in the log when the progress bar is off (null: none)"}

  robustness:
    type: object
    additionalProperties: false
    default: {}
    description: >
      checkpoints, failure diagnostics and the resource guard of `sandrepro run`
      (docs/robustness.md); none of these changes the results
    properties:
      checkpoint: {type: boolean, default: true, description: "write checkpoints and resume from one"}
      checkpoint_interval_steps: {type: [integer, "null"], minimum: 1, default: null, description: "time steps between checkpoints, checked at each history row (null: by minutes only)"}
      checkpoint_interval_minutes: {type: number, exclusiveMinimum: 0, default: 2.0, description: "wall-clock minutes between checkpoints"}
      checkpoint_dir: {type: [string, "null"], default: null, description: "directory of the checkpoint file (null: beside the output)"}
      energy_error_limit: {type: number, exclusiveMinimum: 0, default: 0.25, description: "stop when the relative energy balance error exceeds it"}
      penetration_limit: {type: number, exclusiveMinimum: 0, default: 0.1, description: "mm; stop when the largest contact penetration exceeds it"}
      wall_time_limit_minutes: {type: number, exclusiveMinimum: 0, default: 240.0, description: "warn before a run estimated to take longer (minutes)"}
      memory_limit_mb: {type: [number, "null"], exclusiveMinimum: 0, default: null, description: "MB; warn before a run estimated to need more (null: 80 % of the machine's memory)"}
      throughput: {type: number, exclusiveMinimum: 0, default: 2.0e+7, description: "element updates per second ((triangles + cohesive) x steps / s) of the wall-time estimate"}

  friction:
    type: object
    additionalProperties: false
    required: [particle]
    properties:
      particle: {type: number, minimum: 0, maximum: 1, description: "Coulomb coefficient"}
      wheel_rail: {type: number, minimum: 0, maximum: 1, default: 0.0}

  convergence:
    type: object
    additionalProperties: false
    default: {}
    description: >
      convergence study: configured cases rerun with numerical choices changed
      (workflow/rules/convergence.smk, target `convergence`); the report compares each
      variant's peak mu, post-fracture mean mu and final fragment count with the base run's.
      Optional: without cases or variants, nothing is rerun.
    properties:
      cases:
        type: array
        items: {type: string}
        default: []
        description: "configured case names (empty: no convergence runs)"
      tolerance: {type: number, exclusiveMinimum: 0, default: 0.05, description: "largest relative change of a measure against the base run that counts as converged"}
      variants:
        type: object
        default: {}
        description: "variant name -> {config key: value} given to `sandrepro run --set` (dotted keys, e.g. simulation.wheel_speed); a variant set to null is off"
        propertyNames: {pattern: "^[A-Za-z0-9_]+$"}
        additionalProperties:
          type: [object, "null"]
          propertyNames: {pattern: "^[A-Za-z_][A-Za-z0-9_]*(\\.[A-Za-z_][A-Za-z0-9_]*)*$"}

  spread:
    type: object
    additionalProperties: false
    default: {}
    description: >
      numerical spread of the braking runs (workflow/rules/spread.smk, target `spread`): each
      configured case rerun once per shift with the particle(s) moved along the rail; claims
      3, 6 and 8 count a braking difference only where it exceeds the spread of the base run
      and its copies (sandrepro.analysis.spread). No run reads this block
      (sandrepro.io.provenance.RUN_NEUTRAL_BLOCKS). Optional: without cases, nothing is rerun.
    properties:
      cases:
        type: array
        items: {type: string}
        uniqueItems: true
        default: []
        description: "configured case names rerun (empty: no spread runs; the claims say 'spread not measured')"
      shifts_mm:
        type: array
        items: {type: number}
        uniqueItems: true
        default: [0.01, -0.01, 0.02]
        description: "mm, one copy per entry: particles.start of the copy is the configured start plus this (along the rail)"

  analysis:
    type: object
    additionalProperties: false
    default: {}
    description: >
      the analysis stage (study datasets, figures, report); no run reads this block, so it is
      left out of a run's config hash (sandrepro.io.provenance.ANALYSIS_ONLY_BLOCKS)
    properties:
      grid_step_mm: {type: number, exclusiveMinimum: 0, default: 0.5, description: "mm, spacing of the common wheel-displacement grid of the study datasets"}
      allow_mixed: {type: boolean, default: false, description: "let the report combine run files of different solver or config hashes (marked in its claims table); by default it refuses them (the report's --allow-mixed: snakemake --config 'analysis={allow_mixed: true}')"}
      animations:
        type: array
        items: {type: string}
        uniqueItems: true
        default: []
        description: "cases whose animation (results/animations/CASE.gif) the report shows beside the case's adhesion curve; none by default"

  cases:
    type: array
    minItems: 1
    items:
      type: object
      additionalProperties: false
      required: [study, label, operation, particle]
      properties:
        study: {type: string, enum: [size, shape, number]}
        label: {type: string, pattern: "^[A-Za-z0-9.]+$"}
        operation: {type: string, enum: [traction, braking]}
        count: {type: integer, minimum: 1, default: 1}
        particle:
          type: object
          additionalProperties: false
          oneOf:
            - required: [diameter]
            - required: [axes]
            - required: [outline]
          properties:
            diameter: {type: number, exclusiveMinimum: 0, description: "mm"}
            axes:
              type: array
              minItems: 2
              maxItems: 2
              items: {type: number, exclusiveMinimum: 0}
              description: "full major and minor axes, mm, major first"
            outline:
              type: array
              minItems: 3
              items:
                type: array
                minItems: 2
                maxItems: 2
                items: {type: number}
              description: >
                a particle of your own shape: the corners [x, y] (mm) of a simple closed
                polygon, in order (either sense; the first point is not repeated). It is
                meshed like the ellipses and placed by its bounding box, whose width and
                height stand for the major and minor axes; where it lies in x, y does not
                matter
