# rsl_rl OffPolicyRunner + SAC (rsl-rl-lib 6.x layout), used as is: s2r train policy=sac
runner: OffPolicyRunner
num_steps_per_env: 4        # env steps per iteration between the SAC updates
save_interval: 100
obs_groups:
  actor: [policy]
  critic: [critic]
logger: tensorboard
algorithm:
  class_name: SAC
  num_updates: 8            # gradient steps per iteration
  batch_size: 2048
  num_return_steps: 3
  gamma: 0.98
  tau: 0.01
  num_warmup_transitions: 20000   # uniform random actions until this many transitions are stored
  replay_buffer_capacity: 1000000 # transitions across all environments
  actor_learning_rate: 3.0e-4
  critic_learning_rate: 3.0e-4
  alpha_learning_rate: 3.0e-4
  init_alpha: 0.01
  critic_loss_type: categorical
  num_bins: 101
  value_range: [-5.0, 5.0]
  reward_normalization: true
  exploration_type: held
actor:
  class_name: MLPModel
  hidden_dims: [128, 128, 128]
  activation: elu
  obs_normalization: true
  distribution_cfg:
    class_name: SquashedGaussianDistribution
    init_std: 0.5
critic:
  class_name: QMLPModel
  hidden_dims: [128, 128, 128]
  activation: elu
  obs_normalization: true
