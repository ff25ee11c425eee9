# s2r sysid: identify Params from logs (transfer/apps/sysid_app.py, sysid/)
#   s2r sysid robot=littledog logs=[target.mcap] params=[joint/.*/damping,actuator/.*/kp,body/trunk/mass]
defaults:
  - robot: littledog
  - _self_

logs: []              # log files of s2r rollout (read by transfer.logs.read_log)
params: []            # Param addresses, one number each (shared by the elements a regex matches)
method: trajectory    # trajectory | delay | regressor | all
window_s: 0.5         # replayed windows [s], each started from a logged state
max_windows: 48       # at most this many windows, spread over the logs (runtime); null: all
noise:                # sensor noise std the residual is weighted by (the intervals re-estimate it)
  qpos: 0.001         # [rad], [m]
  qvel: 0.02          # [rad/s], [m/s]
bounds: {}            # prior ranges {address: [low, high]}; defaults in sysid/params.py
rel_ci: 0.05          # identifiable: 95% half-width at most this fraction of the value
max_iters: 30         # Levenberg-Marquardt iterations per fit
rounds: 8             # at most: round 0 from nominal on a few windows, then every window until stable
seed: 0
nthread: null         # rollout threads; null: all cores
set: null             # ad-hoc Params written into the model the windows replay in: the nominal a fit starts from
                      # and the value of every Param not fitted (trajectory and delay; the regressor reads masses from the logs)
report: true          # mujoco.sysid's HTML report of a few windows (sysid_report/report.html)
to_dr:                # the DR config written beside identified.yaml (dr=from_sysid reads the same)
  width: 2.0
  floor: 0.01
  unidentified: prior

hydra:
  run:
    dir: outputs/sysid/${now:%Y-%m-%d_%H-%M-%S}_${pid:}
  sweep:
    dir: multirun/sysid/${now:%Y-%m-%d_%H-%M-%S}_${pid:}
    subdir: ${hydra.job.num}_${hydra.job.override_dirname}
  job:
    chdir: false
    config:
      override_dirname:   # sweep subdirs like 0_robot-go1: a path that is a valid override value
        kv_sep: '-'
        item_sep: _
        exclude_keys: [run, runs, dr_run, none_run, logs, model, out, identified, sysid_result, residual, nthread, torch_threads]   # paths and threads name no job
