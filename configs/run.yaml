# s2r run: a baseline controller on one robot (see transfer/apps/run.py)
defaults:
  - robot: littledog
  - controller: ${robot}   # controller/<robot>.yaml picks the robot's baseline
  - terrain: flat
  - _self_

duration_s: 10.0
num_envs: 1          # identical environments unless `set` or DR differ
nthread: null        # null: all cores
seed: 0
video: true
set: null            # ad-hoc Params for every env: set={body/trunk/mass:3.5,actuator/.*/kp:'*0.8'}

hydra:
  run:
    dir: outputs/run/${now:%Y-%m-%d_%H-%M-%S}_${pid:}
  sweep:
    dir: multirun/run/${now:%Y-%m-%d_%H-%M-%S}_${pid:}
    subdir: ${hydra.job.num}_${hydra.job.override_dirname}
  job:
    chdir: false
    config:
      override_dirname:   # sweep subdirs like 0_robot-go1: a path that is a valid override value
        kv_sep: '-'
        item_sep: _
        exclude_keys: [run, runs, dr_run, none_run, logs, model, out, identified, sysid_result, residual, nthread, torch_threads]   # paths and threads name no job
