# Wide DR for any servo-driven robot with a control-history buffer (transfer/dr/).
# Every entry is reachable from the command line: dr.kp.high=1.5, or dr.delay=null to drop it.
# The hopper has plain motors and no delay buffer: drop kp, kd and delay (dr.kp=null ...).
mass:                  # mass and inertia of every body, scaled together (stays a valid body)
  _target_: transfer.dr.InertiaTerm
  body: .*
  low: 0.7
  high: 1.3
  distribution: uniform
  per_element: true
com:                   # CoM of every body, offset [m]
  _target_: transfer.dr.ParamTerm
  param: body/.*/com
  low: -0.02
  high: 0.02
  mode: offset
  distribution: uniform
  per_element: true
friction:              # sliding friction: MuJoCo uses the larger geom's, so ground and robot share one factor
  _target_: transfer.dr.ParamTerm
  param: geom/.*/friction
  low: 0.5
  high: 1.5
  per_element: false
  mode: scale
  distribution: uniform
torsional_friction:
  _target_: transfer.dr.ParamTerm
  param: geom/.*/torsional_friction
  low: 0.5
  high: 2.0
  distribution: loguniform
  per_element: false
  mode: scale
rolling_friction:
  _target_: transfer.dr.ParamTerm
  param: geom/.*/rolling_friction
  low: 0.5
  high: 2.0
  distribution: loguniform
  per_element: false
  mode: scale
ground_contact:        # ground solref: timeconst × [0.5, 2], damping ratio kept (a direct solref: stiffness × [0.5, 2])
  _target_: transfer.dr.ParamTerm
  param: geom/terrain/solref
  low: [0.5, 1.0]
  high: [2.0, 1.0]
  mode: scale
  distribution: uniform
  per_element: true
joint_damping:
  _target_: transfer.dr.ParamTerm
  param: joint/.*/damping
  low: 0.5
  high: 2.0
  distribution: loguniform
  mode: scale
  per_element: true
joint_frictionloss:    # dry friction [N·m], from none
  _target_: transfer.dr.ParamTerm
  param: joint/.*/frictionloss
  low: 0.0
  high: 0.02
  mode: offset
  distribution: uniform
  per_element: true
armature:
  _target_: transfer.dr.ParamTerm
  param: joint/.*/armature
  low: 0.7
  high: 1.3
  mode: scale
  distribution: uniform
  per_element: true
kp:
  _target_: transfer.dr.ParamTerm
  param: actuator/.*/kp
  low: 0.7
  high: 1.3
  mode: scale
  distribution: uniform
  per_element: true
kd:
  _target_: transfer.dr.ParamTerm
  param: actuator/.*/kd
  low: 0.5
  high: 1.5
  mode: scale
  distribution: uniform
  per_element: true
strength:              # peak torque; gear would also move a position servo's set-point
  _target_: transfer.dr.ParamTerm
  param: actuator/.*/torque_limit
  low: 0.8
  high: 1.1
  mode: scale
  distribution: uniform
  per_element: true
delay:                 # one delay for the whole control bus [s], within the robot's max_delay_s
  _target_: transfer.dr.ParamTerm
  param: actuator/.*/delay
  low: 0.0
  high: 0.03
  mode: absolute
  per_element: false
  distribution: uniform
push:                  # sized for a few-kg robot: 0.5 N·s is 0.17 m/s on LittleDog's 3 kg
  _target_: transfer.dr.Push
  interval_s: [1.5, 3.0]
  impulse_n_s: 0.5
gravity_tilt:
  _target_: transfer.dr.GravityTilt
  max_deg: 5.0
obs_noise:             # applied by the policy env, in observation units
  _target_: transfer.dr.ObservationNoise
  std: 0.02
  bias_std: 0.01
terrain:
  # board class, difficulty and seed per environment (training seeds 0-99; held-out B
  # boards use seeds >= 1000); boards are drawn once, when the simulator is built.
  # 4 x 2 m: a 10 s episode at 15 cm/s, half a radian off +x, stays on the board
  # (walking off a narrower board's side ends the episode as a fall)
  _target_: transfer.dr.TerrainTerm
  classes: [flat, rough, slope, steps, stairs, gap, barrier, logs, rocks]
  heights_cm: [0.0, 12.0]
  seeds: [0, 99]
  height_step_cm: 1.0
  size_m: [4.0, 2.0]
curriculum:
  # board difficulty from 0-3 cm to 0-12 cm, one level per training chunk (eval_every
  # iterations) with fewer than 0.25 falls per episode length (10 s) of simulated time;
  # the Param ranges are wide from the start
  _target_: transfer.dr.Curriculum
  start: 0.25
  end: 1.0
  steps: 3
  mode: success
  success_threshold: 0.75
  terms: [terrain]
