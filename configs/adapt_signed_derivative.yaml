# s2r adapt signed_derivative: the LittleDog step-up maneuver adapted to a target by
# signed-derivative policy search (transfer/apps/adapt_signed_derivative.py, transfer/adapt/signed_derivative.py, step_climb.py)
defaults:
  - robot: littledog
  - target: littledog_payload   # the stand-in for the real robot: its Params, not its boards
  - _self_

member: null                    # the target member whose Params are applied (name); null: the first
seed: 0
max_trials: 100
set: null                       # ad-hoc Params on top of the member's (set= wins)
maneuver:
  _target_: transfer.adapt.step_climb.StepClimb
  step_height_m: 0.06
  step_gap_m: 0.03              # front feet to the step's edge [m]
  land_past_edge_m: 0.04
  clearance_m: 0.02
  settle_s: 0.3
  shift_s: 0.6
  lift_s: 0.6
  hold_s: 0.5
  max_shift_m: 0.06             # |u| bound [m]
  shift_rate_m_s: 0.15
  margin_target_m: 0.03         # cost: keep the CoM this far inside the support triangle [m]
  w_margin: 1.0
  w_rate: 0.1
  w_tilt: 0.1
  w_tilt_rate: 0.01
  max_tilt_deg: 20.0            # success: never tilted more, both front feet on the step's top
sd:
  # S: sign of d(state)/d(u) for the states (margin, margin rate, tilt, tilt rate): a shift
  # into the triangle raises the margin and its rate and lowers the tilt toward the lifted leg
  sign: [1.0, 1.0, -1.0, -1.0]
  step_size: 1.0e-3             # alpha
  horizon: null                 # steps t' > t summed; null: to the end of the trial (the paper)
  theta0: [0.0, 0.0, 0.0, 0.0, 0.0]   # over (margin, margin rate, tilt, tilt rate, 1)

hydra:
  run:
    dir: outputs/adapt_sd/${now:%Y-%m-%d_%H-%M-%S}_${pid:}
  job:
    chdir: false
