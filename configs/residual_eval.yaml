# s2r residual eval: nominal, identified and sim + residual on held-out target logs (transfer/apps/residual_eval.py)
defaults:
  - robot: littledog
  - _self_

model: null            # residual.pt of s2r residual fit (null: only the simulators without residual)
logs: ???              # held-out target logs, not used for fitting
identified: null       # identified.yaml of s2r sysid: adds the identified simulator
set: null              # ad-hoc Params on top of every simulator the logs replay in (nominal, identified, residual; set= wins)
horizon_s: 1.0         # open-loop window [s] (>= 1: the headline is at 1 s)
stride_s: 0.25         # a window starts every stride_s of every episode
contact_window: 2      # control steps either side of a touchdown / liftoff
plots: true
nthread: 1
torch_threads: 1

hydra:
  run:
    dir: outputs/residual_eval/${now:%Y-%m-%d_%H-%M-%S}_${pid:}
  sweep:
    dir: multirun/residual_eval/${now:%Y-%m-%d_%H-%M-%S}_${pid:}
    subdir: ${hydra.job.num}_${hydra.job.override_dirname}
  job:
    chdir: false
    config:
      override_dirname:   # sweep subdirs like 0_robot-go1: a path that is a valid override value
        kv_sep: '-'
        item_sep: _
        exclude_keys: [run, runs, dr_run, none_run, logs, model, out, identified, sysid_result, residual, nthread, torch_threads]   # paths and threads name no job
