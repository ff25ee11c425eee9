robot:
  name: littledog
task:
  _target_: transfer.tasks.walk.WalkTask
  _convert_: all
  command_vx_m_s:
  - 0.1
  - 0.15
  command_yaw_rad_s:
  - -0.3
  - 0.3
  resample_s: 5.0
  episode_s: 15.0
  action_scale: 0.03
  action_clip: 3.0
  tracking_sigma_m_s: 0.08
  yaw_sigma_rad_s: 0.25
  air_time_target_s: 0.1
  clearance_target_m: 0.04
  gait_prior: terrain_crawl
  heading_gain: 1.0
  command_heading_rad:
  - -0.5
  - 0.5
  gait_actions: true
  min_lift: 1.0
  min_stride: 1.0
  gait_hold: false
  gait_action_scale: 1.0
  prior_level_gain: 0.0
  prior_stance_scale: 0.9478
  prior_period_scale: 0.8
  prior_lift_scale: 1.5
  prior_planned_landing: true
  prior_hole_check: true
  prior_speed_scale: 1.2
  tracking_cycles: 0.0
  height_scan: true
  rewards:
    _target_: transfer.tasks.walk.WalkRewards
    tracking_lin_vel: 1.0
    tracking_yaw: 0.5
    lin_vel_z: -2.0
    ang_vel_xy: -0.05
    orientation: -2.0
    base_height: -20.0
    torques: -0.002
    action_rate: -0.005
    feet_air_time: 0.5
    foot_clearance: 0.0
    termination: -5.0
dr:
  mass:
    _target_: transfer.dr.InertiaTerm
    body: .*
    low: 0.7
    high: 1.3
    distribution: uniform
    per_element: true
  com:
    _target_: transfer.dr.ParamTerm
    param: body/.*/com
    low: -0.02
    high: 0.02
    mode: offset
    distribution: uniform
    per_element: true
  friction:
    _target_: transfer.dr.ParamTerm
    param: geom/.*/friction
    low: 0.5
    high: 1.5
    per_element: false
    mode: scale
    distribution: uniform
  torsional_friction:
    _target_: transfer.dr.ParamTerm
    param: geom/.*/torsional_friction
    low: 0.5
    high: 2.0
    distribution: loguniform
    per_element: false
    mode: scale
  rolling_friction:
    _target_: transfer.dr.ParamTerm
    param: geom/.*/rolling_friction
    low: 0.5
    high: 2.0
    distribution: loguniform
    per_element: false
    mode: scale
  ground_contact:
    _target_: transfer.dr.ParamTerm
    param: geom/terrain/solref
    low:
    - 0.5
    - 1.0
    high:
    - 2.0
    - 1.0
    mode: scale
    distribution: uniform
    per_element: true
  joint_damping:
    _target_: transfer.dr.ParamTerm
    param: joint/.*/damping
    low: 0.5
    high: 2.0
    distribution: loguniform
    mode: scale
    per_element: true
  joint_frictionloss:
    _target_: transfer.dr.ParamTerm
    param: joint/.*/frictionloss
    low: 0.0
    high: 0.02
    mode: offset
    distribution: uniform
    per_element: true
  armature:
    _target_: transfer.dr.ParamTerm
    param: joint/.*/armature
    low: 0.7
    high: 1.3
    mode: scale
    distribution: uniform
    per_element: true
  kp:
    _target_: transfer.dr.ParamTerm
    param: actuator/.*/kp
    low: 0.7
    high: 1.3
    mode: scale
    distribution: uniform
    per_element: true
  kd:
    _target_: transfer.dr.ParamTerm
    param: actuator/.*/kd
    low: 0.5
    high: 1.5
    mode: scale
    distribution: uniform
    per_element: true
  strength:
    _target_: transfer.dr.ParamTerm
    param: actuator/.*/torque_limit
    low: 0.8
    high: 1.1
    mode: scale
    distribution: uniform
    per_element: true
  delay:
    _target_: transfer.dr.ParamTerm
    param: actuator/.*/delay
    low: 0.0
    high: 0.03
    mode: absolute
    per_element: false
    distribution: uniform
  push:
    _target_: transfer.dr.Push
    interval_s:
    - 1.5
    - 3.0
    impulse_n_s: 0.5
  gravity_tilt:
    _target_: transfer.dr.GravityTilt
    max_deg: 5.0
  obs_noise:
    _target_: transfer.dr.ObservationNoise
    std: 0.02
    bias_std: 0.01
  terrain: null
  curriculum: null
  terrain_levels:
    _target_: transfer.dr.TerrainLevels
    classes:
    - rough
    - slope
    - steps
    - stairs
    - gap
    - barrier
    - logs
    - rocks
    heights_cm:
    - 1.0
    - 12.0
    levels: 10
    seeds:
    - 0
    - 99
    boards_per_level: 2
    size_m:
    - 2.0
    - 2.0
    max_start_level: 4
    promote_fraction: null
    demote_fraction: 0.5
  scan_noise:
    _target_: transfer.dr.ScanNoise
    noise_m: 0.027
  map_offset:
    _target_: transfer.dr.MapOffset
    xy_m: 0.02
    z_m: 0.01
    yaw_rad: 0.02
  scan_latency:
    _target_: transfer.dr.ScanLatency
    steps:
    - 0
    - 2
  scan_dropout:
    _target_: transfer.dr.ScanDropout
    rate: 0.02
terrain:
  kind: flat
  height_cm: 0.0
  seed: 0
policy:
  runner: OnPolicyRunner
  num_steps_per_env: 24
  save_interval: 50
  obs_groups:
    actor:
    - policy
    critic:
    - critic
  logger: tensorboard
  algorithm:
    class_name: policies.batched_values:BatchedValuePPO
    num_learning_epochs: 5
    num_mini_batches: 4
    clip_param: 0.2
    gamma: 0.99
    lam: 0.95
    value_loss_coef: 1.0
    entropy_coef: 0.005
    learning_rate: 0.001
    max_grad_norm: 1.0
    schedule: adaptive
    desired_kl: 0.01
  actor:
    class_name: MLPModel
    hidden_dims:
    - 128
    - 128
    - 128
    activation: elu
    obs_normalization: true
    distribution_cfg:
      class_name: GaussianDistribution
      init_std: 0.5
  critic:
    class_name: MLPModel
    hidden_dims:
    - 128
    - 128
    - 128
    activation: elu
    obs_normalization: true
num_envs: 512
max_iterations: 925
time_budget_s: 3600
eval_every: 25
max_diverged_fraction: 0.2
eval_episodes: 20
eval_duration_s: 20.0
walk_command:
- 0.1
- 0.0
walk_success_rate: 0.9
heldout_target: littledog_b
heldout_every: 10
heldout_episodes: 2
history_len: 0
residual: null
resume: false
set: null
seed: 0
nthread: null
torch_threads: 1
torch_update_threads: 2
dr_name: perceptive
run_dir: outputs/train/2026-12-25_08-46-58_16467
