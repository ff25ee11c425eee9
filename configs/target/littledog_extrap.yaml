# Extrapolation: LittleDog with Params beyond the ranges of the littledog DR, as RMA's
# test ranges are wider than its training ranges (Kumar et al. 2021). Training ranges
# (configs/dr/littledog.yaml): trunk mass x[0.9, 1.25], CoM +-1.5 cm, friction [0.5, 1.25],
# kp x[0.8, 1.2], kd x[0.7, 1.3], torque limit x[0.85, 1.05], delay [0, 20] ms. Each member
# goes past one bound (or several, `combo`) by about half the training width or more.
# Flat ground unless named; the adaptation study evaluates it (s2r adapt eval).
name: littledog_extrap
robot: littledog
duration_s: 20.0
success_distance_m: 1.2     # 6 cm/s on average at the 10 cm/s command, without a fall
command_speed_cm_s: 10.0
perturbation: {xy_m: 0.02, yaw_rad: 0.1, joint_rad: 0.05}
members:
  heavy_1.45: {set: {body/trunk/mass: '*1.45'}}
  light_0.75: {set: {body/trunk/mass: '*0.75'}}
  payload_front: {set: {body/trunk/mass: '*1.3', body/trunk/com: [0.03, 0.0, 0.0]}}
  slippery_0.35: {set: {geom/.*/friction: 0.35}}   # every geom: contact friction is the max of the pair
  kp_0.6: {set: {actuator/.*/kp: '*0.6'}}
  kp_1.4: {set: {actuator/.*/kp: '*1.4'}}
  kd_0.4: {set: {actuator/.*/kd: '*0.4'}}
  torque_0.7: {set: {actuator/.*/torque_limit: '*0.7'}}
  delay_30ms: {set: {actuator/.*/delay: 0.03}}
  combo: {set: {body/trunk/mass: '*1.35', actuator/.*/kp: '*0.7', geom/.*/friction: 0.4, actuator/.*/delay: 0.025}}
  combo_rough: {set: {body/trunk/mass: '*1.35', actuator/.*/kp: '*0.7', geom/.*/friction: 0.4, actuator/.*/delay: 0.025},
                terrain: {kind: rough, height_cm: 3.0, seed: 1900, size_m: [4.0, 1.0]}}
