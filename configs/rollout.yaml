# s2r rollout: record a controller or excitation under a target to MCAP (transfer/apps/rollout.py)
defaults:
  - robot: littledog
  - controller: ${robot}
  - target: ${robot}_b     # configs/target/<robot>_b.yaml
  - _self_

member: null          # one member of the target by name; null: every member
floor: member         # member: on the member's board; flat: the member's robot on the flat floor (what s2r sysid replays on)
episodes: 5           # per member (one Sim of this many environments)
duration_s: null      # episode length [s]; null: the target's duration_s
out: null             # the log; null: <run dir>/rollouts.mcap
overwrite: false      # replace an existing out= (else the run refuses it and writes nothing)
seed: 0
nthread: null
set: null             # ad-hoc Params on top of every member's own (set= wins; logged with them)
noise:                # Gaussian sensor noise on the logged qpos / qvel (truth stays in the sim)
  qpos_std: 0.0       # [rad], [m]
  qvel_std: 0.0       # [rad/s], [m/s]
log:                  # transfer.logs.LogWriter options
  float_dtype: float32   # float64 doubles the file (sim data compresses poorly)
  flush_every_s: 1.0     # data per chunk: the most a killed recorder loses [s]
  view_hz: 50.0          # the Foxglove plot channels (protobuf) and 3D transforms [Hz]; 0: none
  compression: lz4       # chunks: lz4 (fastest to write and read), zstd (files 15-25 % smaller), none
  foxglove_3d: true      # the model attached, /s2r/scene and /s2r/tf for Foxglove's 3D panel (at view_hz); false: none

hydra:
  run:
    dir: outputs/rollout/${now:%Y-%m-%d_%H-%M-%S}_${pid:}
  sweep:
    dir: multirun/rollout/${now:%Y-%m-%d_%H-%M-%S}_${pid:}
    subdir: ${hydra.job.num}_${hydra.job.override_dirname}
  job:
    chdir: false
    config:
      override_dirname:   # sweep subdirs like 0_robot-go1: a path that is a valid override value
        kv_sep: '-'
        item_sep: _
        exclude_keys: [run, runs, dr_run, none_run, logs, model, out, identified, sysid_result, residual, nthread, torch_threads]   # paths and threads name no job
