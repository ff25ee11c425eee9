# RMA (Kumar et al. 2021) for `s2r train adapt=rma` (policies/adapt_train.py):
# phase 1 a PPO teacher reading the true Params through an encoder to a latent,
# phase 2 an adaptation module regressing that latent from proprioception history.
method: rma
history_len: 50              # steps of policy observations (0.5 s at LittleDog's 100 Hz); RMA: 50
teacher:                     # merged into the PPO actor of configs/policy (policies/adapt_models.py)
  latent_dim: 8              # RMA: 8-D from 17 parameters
  encoder_dims: [64, 32]
student:
  iterations: 400            # phase-2 iterations (one rollout of num_steps_per_env each)
  time_budget_s: 300         # or this much wall time [s]
  eval_every: 25             # iterations between nominal checks (and progress lines)
  model:                     # StudentModel's adaptation module; the MLP head is the teacher's
    embed_dims: [32, 32]     # per-step embedding (RMA: 2-layer MLP to 32)
    conv: [[32, 8, 4], [32, 5, 1], [32, 5, 1]]   # [channels, kernel, stride] over time (RMA's)
    context: latent          # latent: ẑ (RMA); params: encoder(estimated Params)
  algorithm:                 # policies/adapt_algorithm.py, on rsl_rl's DistillationRunner
    class_name: policies.adapt_algorithm:LatentRegression
    num_learning_epochs: 2
    num_mini_batches: 4
    learning_rate: 1.0e-3
    max_grad_norm: 1.0
    latent_weight: 1.0       # |ẑ − z|²
    nll_weight: 0.1          # Gaussian NLL of the online Param estimator
    action_weight: 0.0       # optional behaviour cloning of the teacher's actions
