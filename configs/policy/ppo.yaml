# rsl_rl OnPolicyRunner + PPO (rsl-rl-lib 6.x layout); the PPO computes its values once per rollout (policies/batched_values.py)
runner: OnPolicyRunner
num_steps_per_env: 24
save_interval: 50
obs_groups:
  actor: [policy]
  critic: [critic]
logger: tensorboard
algorithm:
  class_name: "policies.batched_values:BatchedValuePPO"   # rsl_rl PPO, its values computed once per rollout
  num_learning_epochs: 5
  num_mini_batches: 4
  clip_param: 0.2
  gamma: 0.99
  lam: 0.95
  value_loss_coef: 1.0
  entropy_coef: 0.005
  learning_rate: 1.0e-3
  max_grad_norm: 1.0
  schedule: adaptive
  desired_kl: 0.01
actor:
  class_name: MLPModel
  hidden_dims: [128, 128, 128]
  activation: elu
  obs_normalization: true
  distribution_cfg:
    class_name: GaussianDistribution
    init_std: 0.5
critic:
  class_name: MLPModel
  hidden_dims: [128, 128, 128]
  activation: elu
  obs_normalization: true
