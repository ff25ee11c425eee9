# s2r dr show: a DR config's terms on a robot, with absolute bounds (transfer/apps/dr_show.py)
defaults:
  - robot: littledog
  - dr: wide
  - _self_

samples: 2000      # draws per Param for dr_samples.png
seed: 0
plot: true

hydra:
  run:
    dir: outputs/dr_show/${now:%Y-%m-%d_%H-%M-%S}_${pid:}
  sweep:
    dir: multirun/dr_show/${now:%Y-%m-%d_%H-%M-%S}_${pid:}
    subdir: ${hydra.job.num}_${hydra.job.override_dirname}
  job:
    chdir: false
    config:
      override_dirname:   # sweep subdirs like 0_robot-go1: a path that is a valid override value
        kv_sep: '-'
        item_sep: _
        exclude_keys: [run, runs, dr_run, none_run, logs, model, out, identified, sysid_result, residual, nthread, torch_threads]   # paths and threads name no job
