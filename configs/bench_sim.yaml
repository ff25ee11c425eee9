# s2r bench sim: raw mujoco.batch vs framework env-step throughput (transfer/apps/bench_sim.py)
defaults:
  - robot: littledog
  - _self_

num_envs: 512
steps: 100        # env steps per trial
repeats: 8        # trials of each arm, in rotating order; the median of the paired ratios is reported
nthread: null     # null: all cores
seed: 0
set: null         # ad-hoc Params on top of the per-env randomization (set= wins)
scan: false       # true: also time the height scan on boards of every class, its share of the env step
peer: null        # gymnasium: also time gymnasium's Sync/AsyncVectorEnv on the same model (extra: bench)
peer_num_envs: 64 # envs of the peer comparison (AsyncVectorEnv: one worker process each)

hydra:
  run:
    dir: outputs/bench_sim/${now:%Y-%m-%d_%H-%M-%S}_${pid:}
  sweep:
    dir: multirun/bench_sim/${now:%Y-%m-%d_%H-%M-%S}_${pid:}
    subdir: ${hydra.job.num}_${hydra.job.override_dirname}
  job:
    chdir: false
    config:
      override_dirname:   # sweep subdirs like 0_robot-go1: a path that is a valid override value
        kv_sep: '-'
        item_sep: _
        exclude_keys: [run, runs, dr_run, none_run, logs, model, out, identified, sysid_result, residual, nthread, torch_threads]   # paths and threads name no job
