# Narrow DR for any servo-driven robot: a few percent around nominal (transfer/dr/).
# Every entry is reachable from the command line: dr.kp.high=1.1, or dr.kp=null to drop it.
# Robots with plain motors (the hopper's thrust) have no kp/kd: drop those with dr.kp=null dr.kd=null.
mass:                  # mass and inertia of every body, scaled together
  _target_: transfer.dr.InertiaTerm
  body: .*
  low: 0.95
  high: 1.05
  distribution: uniform
  per_element: true
com:                   # CoM of every body, offset [m]
  _target_: transfer.dr.ParamTerm
  param: body/.*/com
  low: -0.005
  high: 0.005
  mode: offset
  distribution: uniform
  per_element: true
friction:              # MuJoCo uses the larger geom friction: scale ground and robot together
  _target_: transfer.dr.ParamTerm
  param: geom/.*/friction
  low: 0.9
  high: 1.1
  per_element: false
  mode: scale
  distribution: uniform
joint_damping:
  _target_: transfer.dr.ParamTerm
  param: joint/.*/damping
  low: 0.8
  high: 1.2
  mode: scale
  distribution: uniform
  per_element: true
kp:
  _target_: transfer.dr.ParamTerm
  param: actuator/.*/kp
  low: 0.95
  high: 1.05
  mode: scale
  distribution: uniform
  per_element: true
kd:
  _target_: transfer.dr.ParamTerm
  param: actuator/.*/kd
  low: 0.9
  high: 1.1
  mode: scale
  distribution: uniform
  per_element: true
gravity_tilt:          # up to 1 degree of slope
  _target_: transfer.dr.GravityTilt
  max_deg: 1.0
