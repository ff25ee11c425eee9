# s2r adapt eval: adaptive vs DR-only vs oracle vs no DR on held-out targets, with the
# online estimator's calibration and latency (transfer/apps/adapt_eval.py)
defaults:
  - robot: littledog
  - _self_

run: null            # a run of `s2r train adapt=rma`: the student (adaptive), its teacher in run/teacher (oracle)
dr_run: null         # a DR-only run of `s2r train` (method dr); null leaves it out
sysid_run: null      # a run of `s2r train dr=from_sysid sysid_result=...` (method sysid); null leaves it out
none_run: null       # a run of `s2r train dr=none` (method none); null leaves it out
targets: ['${robot.name}_b', '${robot.name}_extrap']   # configs/target/ (generated from littledog_* for a new robot)
episodes: 10         # per member and method
seed: 0
nthread: null
torch_threads: 1
set: null            # ad-hoc Params on top of every target member's, after the training DR's draws of calibration,
                     # and on the robot latency's jumps start from (set= wins, except over a jump)
calibration:
  at_s: 3.0          # read the estimate this long into each episode [s]
  duration_s: 3.5
  dr_episodes: 64    # fresh draws of the run's training DR, flat ground
  member_episodes: 4 # per target member
  correlation_episodes: 96   # other fresh training-DR draws: the estimator's error correlations
  coupled: 0.5       # |correlation| >= this couples two Params' open intervals (estimates.intervals)
latency:
  duration_s: 8.0
  jump_s: 4.0        # the Params jump from nominal at this time [s]
  episodes: 16
  jumps:             # name: ParameterSet applied at jump_s
    payload: {body/@base/mass: '*1.2'}
    weak_servos: {actuator/.*/kp: '*0.8'}
    slippery: {geom/.*/friction: 0.55}

hydra:
  run:
    dir: outputs/adapt_eval/${now:%Y-%m-%d_%H-%M-%S}_${pid:}
  job:
    chdir: false
