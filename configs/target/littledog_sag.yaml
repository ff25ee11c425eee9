# Sagging actuators: LittleDog with its torque limits swept from the edge of the wide DR
# (configs/dr/wide.yaml, the perceptive preset's base: strength x[0.8, 1.1]) down to
# x0.40 in steps of 0.05, everything else nominal (a draining battery, worn motors). On
# littledog_far and littledog_weak the perceptive base's methods separated on the torque
# limit alone (x0.55: adaptive and oracle 10/10, dr 0/10 with the seed-0 policies); this
# family sweeps that one Param to ask where each method stops walking. Written after those
# seed-0 results and before any evaluation of this family; seeds 1 and 2 test it. Flat
# ground; s2r adapt eval compares the methods on it.
name: littledog_sag
robot: littledog
duration_s: 20.0
success_distance_m: 1.2     # 6 cm/s on average at the 10 cm/s command, without a fall
command_speed_cm_s: 10.0
perturbation: {xy_m: 0.02, yaw_rad: 0.1, joint_rad: 0.05}
members:
  tau0.75: {set: {actuator/.*/torque_limit: '*0.75'}}
  tau0.70: {set: {actuator/.*/torque_limit: '*0.70'}}
  tau0.65: {set: {actuator/.*/torque_limit: '*0.65'}}
  tau0.60: {set: {actuator/.*/torque_limit: '*0.60'}}
  tau0.55: {set: {actuator/.*/torque_limit: '*0.55'}}
  tau0.50: {set: {actuator/.*/torque_limit: '*0.50'}}
  tau0.45: {set: {actuator/.*/torque_limit: '*0.45'}}
  tau0.40: {set: {actuator/.*/torque_limit: '*0.40'}}
