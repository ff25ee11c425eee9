# s2r train: PPO with rsl_rl on the batched simulator (transfer/apps/train.py, policies/train_job.py)
defaults:
  - robot: littledog
  - task: walk
  - dr: ${robot}           # dr/<robot>.yaml; generated from dr/littledog.yaml for a robot without one
  - terrain: flat
  - policy: ppo
  - adapt: null            # adapt=rma: privileged teacher + adaptation module (configs/adapt/)
  - _self_
  - preset: null           # preset=perceptive: the height scan, dr=perceptive, 60 minutes (configs/preset/)

num_envs: 512
max_iterations: 1500
time_budget_s: 900         # stop after this much wall time [s]
eval_every: 25             # iterations between nominal evaluations (and progress lines)
max_diverged_fraction: 0.2 # stop when more of a chunk's episodes than this diverge (MuJoCo reset them)
eval_episodes: 20
eval_duration_s: 20.0
walk_command: [0.10, 0.0]  # (vx [m/s], yaw rate [rad/s]) of the nominal evaluation
walk_success_rate: 0.9     # time_to_walk_s: first time nominal success reaches this
heldout_target: null       # a target (littledog_b) checked every heldout_every chunks: measured, never used to pick best.pt
heldout_every: 10
heldout_episodes: 2        # per member of the held-out target
history_len: 0             # >0 adds the `history` observation group (adaptation)
residual: null             # residual.pt of s2r residual fit: train in MuJoCo + the gated residual
resume: false              # continue from the latest checkpoint in run_dir
set: null                  # ad-hoc Params pinned in every env after the DR's draws (set= wins), and in the nominal checks
seed: 0
nthread: null
torch_threads: 1          # 1: torch's OpenMP threads would spin against the physics threads
torch_update_threads: 2    # threads of the PPO update, while the physics is idle (1.6x faster on 2 cores); null: torch_threads
dr_name: ${hydra:runtime.choices.dr}
run_dir: outputs/train/${now:%Y-%m-%d_%H-%M-%S}_${pid:}

hydra:
  run:
    dir: ${run_dir}
  sweep:
    dir: multirun/train/${now:%Y-%m-%d_%H-%M-%S}_${pid:}
    subdir: ${hydra.job.num}_${hydra.job.override_dirname}
  job:
    chdir: false
    config:
      override_dirname:   # sweep subdirs like 0_robot-go1: a path that is a valid override value
        kv_sep: '-'
        item_sep: _
        exclude_keys: [run, runs, dr_run, none_run, logs, model, out, identified, sysid_result, residual, nthread, torch_threads]   # paths and threads name no job
