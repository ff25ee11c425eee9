# s2r eval: a controller or policy on every member of a held-out target (transfer/apps/eval.py)
defaults:
  - robot: littledog
  - controller: ${robot}
  - target: ${robot}_b      # configs/target/<robot>_b.yaml: the robot's held-out target
  - _self_

episodes: 20
baseline: true      # evaluate the robot's baseline controller
method: null        # its name in the tables; default: the controller's name (trot, hop)
methods: null       # more methods: {name: controller config, ...} (e.g. {toy: {_target_: mymodule.Toy}})
run: null           # a training run directory: its policy is evaluated too, named by the method it recorded
runs: null          # or several: {name: run_dir, ...}
seed: 0
nthread: null
torch_threads: 1    # policy inference on one thread (OpenMP spin threads starve the physics)
set: null           # ad-hoc Params on top of every target member's own (set= wins): set={body/trunk/mass:'*1.2'}

hydra:
  run:
    dir: outputs/eval/${now:%Y-%m-%d_%H-%M-%S}_${pid:}
  sweep:
    dir: multirun/eval/${now:%Y-%m-%d_%H-%M-%S}_${pid:}
    subdir: ${hydra.job.num}_${hydra.job.override_dirname}
  job:
    chdir: false
    config:
      override_dirname:   # sweep subdirs like 0_robot-go1: a path that is a valid override value
        kv_sep: '-'
        item_sep: _
        exclude_keys: [run, runs, dr_run, none_run, logs, model, out, identified, sysid_result, residual, nthread, torch_threads]   # paths and threads name no job
