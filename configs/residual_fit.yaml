# s2r residual fit: a gated residual Δ(s, a) from target logs (transfer/apps/residual_fit.py)
defaults:
  - robot: littledog
  - _self_

logs: ???              # target logs to fit on (s2r rollout), e.g. [outputs/rollout/x/rollouts.mcap]
identified: null       # identified.yaml of s2r sysid: fit against the identified simulator (null: nominal)
out: null              # the model file; null: <run dir>/residual.pt
set: null              # ad-hoc Params of the simulator the logs replay in, on top of identified= (set= wins); the model keeps them
net:
  kind: mlp            # mlp (all joints at once) | graph (one module shared by every joint, any joint count)
  features: null       # null: the kind's default (transfer/residual/features.py); add dctrl for delays
  hidden: [64, 64]
  members: 5           # ensemble size: its spread is one of the gate's two signals
train:
  steps: 2000          # minibatch updates (every member at once)
  batch: 256           # transitions per member and update
  lr: 0.003
  weight_decay: 1.0e-5
  eval_every: 100      # validation loss, best weights kept
  seed: 0
val_fraction: 0.25     # whole episodes held out for early stopping and the gate thresholds
label:
  eps_nm: 0.02         # finite-difference push for the Jacobian dv/dτ [N·m]
  newton: 2            # Gauss-Newton steps, each with a fresh Jacobian
  refine: 1            # chord steps after them (Jacobian kept)
  chunk: 256           # transitions per Batch of (J + 1) x chunk simulations
gate:
  quantile: 0.99       # thresholds: this quantile of distance and spread on validation
  zero_at: 2.0         # the gate reaches exactly 0 at this multiple of a threshold
nthread: 1
torch_threads: 1

hydra:
  run:
    dir: outputs/residual_fit/${now:%Y-%m-%d_%H-%M-%S}_${pid:}
  sweep:
    dir: multirun/residual_fit/${now:%Y-%m-%d_%H-%M-%S}_${pid:}
    subdir: ${hydra.job.num}_${hydra.job.override_dirname}
  job:
    chdir: false
    config:
      override_dirname:   # sweep subdirs like 0_robot-go1: a path that is a valid override value
        kv_sep: '-'
        item_sep: _
        exclude_keys: [run, runs, dr_run, none_run, logs, model, out, identified, sysid_result, residual, nthread, torch_threads]   # paths and threads name no job
