# s2r robustness: perceptive policies' success on a held-out target against map offset and
# scan latency (transfer/apps/robustness.py)
defaults:
  - robot: littledog
  - target: ${robot}_b      # configs/target/<robot>_b.yaml
  - _self_

run: null                  # a perceptive training run (task.height_scan); or several in runs
runs: null                 # {name: run_dir, ...}
map_offsets_cm: [0, 1, 2, 4]   # the map displaced along the walking direction (+x) by this much [cm]
latencies_ms: [0, 20, 40]      # the policy sees the scan of this long ago [ms] (whole control steps)
episodes: 10               # per member, method and condition
seed: 0
nthread: null
torch_threads: 1

hydra:
  run:
    dir: outputs/robustness/${now:%Y-%m-%d_%H-%M-%S}_${pid:}
  sweep:
    dir: multirun/robustness/${now:%Y-%m-%d_%H-%M-%S}_${pid:}
    subdir: ${hydra.job.num}_${hydra.job.override_dirname}
  job:
    chdir: false
    config:
      override_dirname:
        kv_sep: '-'
        item_sep: _
        exclude_keys: [run, runs, nthread, torch_threads]
