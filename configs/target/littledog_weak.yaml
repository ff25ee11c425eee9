# Weak actuators beyond the wide DR (configs/dr/wide.yaml, the perceptive preset's base:
# strength x[0.8, 1.1], every body's mass x[0.7, 1.3], kp x[0.7, 1.3]): the 2^3 grid of
# strength x0.65 or x0.55, trunk mass x1 or x1.4 and kp x1 or x0.6. On littledog_far the
# perceptive base's methods separated on strength alone (torque x0.55: adaptive and oracle
# 10/10, dr 0/10, docs/results.md) and on no other single Param; this family asks whether
# that holds around it. Written before it was evaluated; flat ground; s2r adapt eval
# compares the methods on it.
name: littledog_weak
robot: littledog
duration_s: 20.0
success_distance_m: 1.2     # 6 cm/s on average at the 10 cm/s command, without a fall
command_speed_cm_s: 10.0
perturbation: {xy_m: 0.02, yaw_rad: 0.1, joint_rad: 0.05}
members:
  tau0.65: {set: {actuator/.*/torque_limit: '*0.65'}}
  tau0.55: {set: {actuator/.*/torque_limit: '*0.55'}}
  tau0.65_m1.4: {set: {actuator/.*/torque_limit: '*0.65', body/trunk/mass: '*1.4'}}
  tau0.55_m1.4: {set: {actuator/.*/torque_limit: '*0.55', body/trunk/mass: '*1.4'}}
  tau0.65_kp0.6: {set: {actuator/.*/torque_limit: '*0.65', actuator/.*/kp: '*0.6'}}
  tau0.55_kp0.6: {set: {actuator/.*/torque_limit: '*0.55', actuator/.*/kp: '*0.6'}}
  tau0.65_m1.4_kp0.6: {set: {actuator/.*/torque_limit: '*0.65', body/trunk/mass: '*1.4', actuator/.*/kp: '*0.6'}}
  tau0.55_m1.4_kp0.6: {set: {actuator/.*/torque_limit: '*0.55', body/trunk/mass: '*1.4', actuator/.*/kp: '*0.6'}}
