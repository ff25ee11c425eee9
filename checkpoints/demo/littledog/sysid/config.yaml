robot:
  name: littledog
task:
  _target_: transfer.tasks.walk.WalkTask
  _convert_: all
  command_vx_m_s:
  - 0.0
  - 0.15
  command_yaw_rad_s:
  - -0.3
  - 0.3
  resample_s: 5.0
  episode_s: 10.0
  action_scale: 0.1
  action_clip: 3.0
  tracking_sigma_m_s: 0.08
  yaw_sigma_rad_s: 0.25
  air_time_target_s: 0.1
  gait_prior: trot
  heading_gain: 1.0
  command_heading_rad:
  - -0.5
  - 0.5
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
    termination: -5.0
sysid_result: /tmp/demo_clean/sysid/sysid/identified.yaml
dr:
  identified:
    _target_: sysid.dr_term.IdentifiedTerm
    path: ${sysid_result}
    width: 2.0
    floor: 0.01
    unidentified: prior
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
    class_name: PPO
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
num_envs: 256
max_iterations: 200
time_budget_s: 10000000
eval_every: 20
max_diverged_fraction: 0.2
eval_episodes: 10
eval_duration_s: 20.0
walk_command:
- 0.1
- 0.0
walk_success_rate: 0.9
history_len: 0
residual: null
resume: false
set: null
seed: 0
nthread: null
torch_threads: 1
dr_name: ${hydra:runtime.choices.dr}
run_dir: outputs/train/${now:%Y-%m-%d_%H-%M-%S}_${pid:}
