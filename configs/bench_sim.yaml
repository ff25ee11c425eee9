# s2r bench sim: raw mujoco.batch vs framework env-step throughput (transfer/apps/bench_sim.py)
defaults:
  - robot: littledog
  - _self_

num_envs: 512
steps: 100        # env steps per trial
repeats: 5        # trials of each, alternating; the median is reported
nthread: null     # null: all cores
seed: 0

hydra:
  run:
    dir: outputs/bench_sim/${now:%Y-%m-%d_%H-%M-%S}_${pid:}
  sweep:
    dir: multirun/bench_sim/${now:%Y-%m-%d_%H-%M-%S}_${pid:}
    subdir: ${hydra.job.num}_${hydra.job.override_dirname}
  job:
    chdir: false
