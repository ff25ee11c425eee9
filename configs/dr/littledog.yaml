# LittleDog's default DR (transfer/dr/): build tolerances, a payload, ground friction,
# servo gains and strength, a control delay, pushes and a slope.
# Every entry is reachable from the command line: dr.trunk_mass.high=1.3, dr.push=null.
trunk_mass:            # 2 kg trunk: ±10 % build tolerance, up to +0.5 kg payload
  _target_: transfer.dr.ParamTerm
  param: body/trunk/mass
  low: 0.9
  high: 1.25
  mode: scale
  distribution: uniform
  per_element: true
trunk_com:             # where the payload sits [m]
  _target_: transfer.dr.ParamTerm
  param: body/trunk/com
  low: [-0.015, -0.01, -0.005]
  high: [0.015, 0.01, 0.005]
  mode: offset
  distribution: uniform
  per_element: true
link_mass:             # legs: mass and inertia scaled together, per link
  _target_: transfer.dr.InertiaTerm
  body: .*_(hip|thigh|shin)
  low: 0.85
  high: 1.15
  distribution: uniform
  per_element: true
friction:              # foot-ground friction: MuJoCo uses the larger geom's, so every geom and the ground share it
  _target_: transfer.dr.ParamTerm
  param: geom/.*/friction
  low: 0.5
  high: 1.25
  mode: absolute
  per_element: false
  distribution: uniform
kp:                    # 12 N·m/rad nominal
  _target_: transfer.dr.ParamTerm
  param: actuator/.*/kp
  low: 0.8
  high: 1.2
  mode: scale
  distribution: uniform
  per_element: true
kd:                    # 0.2 N·m·s/rad nominal
  _target_: transfer.dr.ParamTerm
  param: actuator/.*/kd
  low: 0.7
  high: 1.3
  mode: scale
  distribution: uniform
  per_element: true
strength:              # peak torque (1.47 / 1.02 N·m), per motor
  _target_: transfer.dr.ParamTerm
  param: actuator/.*/torque_limit
  low: 0.85
  high: 1.05
  mode: scale
  distribution: uniform
  per_element: true
joint_damping:         # gearbox viscous friction, 0.01 N·m·s/rad nominal
  _target_: transfer.dr.ParamTerm
  param: joint/.*/damping
  low: 0.5
  high: 2.0
  distribution: loguniform
  mode: scale
  per_element: true
delay:                 # 0-20 ms, one for the control bus; the robot's buffer holds 40 ms
  _target_: transfer.dr.ParamTerm
  param: actuator/.*/delay
  low: 0.0
  high: 0.02
  mode: absolute
  per_element: false
  distribution: uniform
push:                  # 0.3 N·s on the 3 kg robot: a 0.1 m/s shove every 3-6 s
  _target_: transfer.dr.Push
  interval_s: [3.0, 6.0]
  impulse_n_s: 0.3
  body: trunk
gravity_tilt:          # up to 3 degrees of slope
  _target_: transfer.dr.GravityTilt
  max_deg: 3.0
