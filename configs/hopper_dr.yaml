# s2r experiment hopper_dr: the seed's domain-randomization toy on the 1-D hopper (SEEDS.md)
seed: 0              # first seed, shown on its own beside the statistics
seeds: 200           # every figure is over seeds seed .. seed + seeds - 1 (~0.2 s of CPU each)

source:
  narrow_traj: 30        # trajectories on the nominal terrain
  wide_terrains: 10      # random terrains (a1 in [0.05, 0.15], a2 in [0.02, 0.08], w1 in [3, 6], w2 in [1, 2])
  wide_traj_per_terrain: 3   # wide_terrains * wide_traj_per_terrain must equal narrow_traj
  steps: 1500            # transitions per trajectory
  z0_m: [0.3, 0.6]       # initial height, uniform
  vz0_m_s: [3.0, 5.5]    # initial vertical velocity, uniform
nominal: {a1: 0.10, a2: 0.05, w1: 4.0, w2: 1.3}   # terrain of the narrow source [m]

target:                  # held-out terrain: one random draw from its own seed stream
  z0_m: 0.5
  vz0_m_s: 4.5
  steps: 500             # open-loop rollout scored by mean |z error| (the headline)
  eval_traj: 10          # extra target trajectories (random starts, source.steps long) for
  horizon: 500           #   one-step errors by contact mode and the error-vs-horizon curve
  stride: 25             #   rollouts start at every stride-th state
  contact_horizon: 500   # contact protocol: open-loop windows of this many steps on the eval
  contact_stride: 25     #   trajectories, every contact_stride-th start, those holding a touchdown

hopper: {mass_kg: 1.0, stiffness_n_m: 200.0, damping_n_s_m: 5.0, gravity_m_s2: 9.81, dt_s: 0.002,
         vx_m_s: 1.5, liftoff_margin_m: 0.001}

published: {narrow_error_m: 0.3298, wide_error_m: 0.2982}   # the seed's single seeded run

hydra:
  run:
    dir: outputs/hopper_dr/${now:%Y-%m-%d_%H-%M-%S}_${pid:}
  job:
    chdir: false
