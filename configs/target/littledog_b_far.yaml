# The B boards on a robot beyond every training range: littledog_b's 6.4 and 8.0 cm boards
# (the same seeds), where the perceptive crawl crosses 70-95 %, on two robots heavier, softer,
# weaker, slipperier and slower than any draw of the wide DR (all-body mass x[0.7, 1.3], kp
# x[0.7, 1.3], torque limit x[0.8, 1.1], friction x[0.5, 1.5] of 1.0, delay [0, 30] ms):
# `mid` trunk x1.35, kp x0.6, torque x0.65, friction 0.4, 35 ms; `far` trunk x1.5, kp x0.5,
# torque x0.55, friction 0.3, 38 ms (the delay buffer holds 40 ms). On flat ground the crawl
# base's adaptive, dr and oracle all walk every littledog_far member, and littledog_sag's down
# to torque x0.45 (9-10 of 10 each), so a family that can separate them has to take the obstacles' margin too. The
# candidate where dr falls 15 points below the oracle on that base; written before any
# evaluation of it. Measured (seed 0, docs/results.md): too far for every method, adaptive /
# dr / oracle 4 / 5 / 4 % pooled, the `far` robot 0 on every board.
name: littledog_b_far
robot: littledog
duration_s: 30.0
success_distance_m: null    # cross the board: start to 10 cm before its far edge
board_size_m: [2.5, 1.0]    # 1.5 m of obstacles after a 1 m flat start zone
command_speed_cm_s: 10.0
perturbation: {xy_m: 0.02, yaw_rad: 0.1, joint_rad: 0.05}
members:
  rocks_6.4_mid: {terrain: {kind: rocks, height_cm: 6.4, seed: 1000}, set: {body/trunk/mass: '*1.35', actuator/.*/kp: '*0.6', actuator/.*/torque_limit: '*0.65', geom/.*/friction: 0.4, actuator/.*/delay: 0.035}}
  rocks_8.0_mid: {terrain: {kind: rocks, height_cm: 8.0, seed: 1001}, set: {body/trunk/mass: '*1.35', actuator/.*/kp: '*0.6', actuator/.*/torque_limit: '*0.65', geom/.*/friction: 0.4, actuator/.*/delay: 0.035}}
  slope_6.4_mid: {terrain: {kind: slope, height_cm: 6.4, seed: 1010}, set: {body/trunk/mass: '*1.35', actuator/.*/kp: '*0.6', actuator/.*/torque_limit: '*0.65', geom/.*/friction: 0.4, actuator/.*/delay: 0.035}}
  slope_8.0_mid: {terrain: {kind: slope, height_cm: 8.0, seed: 1011}, set: {body/trunk/mass: '*1.35', actuator/.*/kp: '*0.6', actuator/.*/torque_limit: '*0.65', geom/.*/friction: 0.4, actuator/.*/delay: 0.035}}
  steps_6.4_mid: {terrain: {kind: steps, height_cm: 6.4, seed: 1020}, set: {body/trunk/mass: '*1.35', actuator/.*/kp: '*0.6', actuator/.*/torque_limit: '*0.65', geom/.*/friction: 0.4, actuator/.*/delay: 0.035}}
  steps_8.0_mid: {terrain: {kind: steps, height_cm: 8.0, seed: 1021}, set: {body/trunk/mass: '*1.35', actuator/.*/kp: '*0.6', actuator/.*/torque_limit: '*0.65', geom/.*/friction: 0.4, actuator/.*/delay: 0.035}}
  barrier_6.4_mid: {terrain: {kind: barrier, height_cm: 6.4, seed: 1030}, set: {body/trunk/mass: '*1.35', actuator/.*/kp: '*0.6', actuator/.*/torque_limit: '*0.65', geom/.*/friction: 0.4, actuator/.*/delay: 0.035}}
  barrier_8.0_mid: {terrain: {kind: barrier, height_cm: 8.0, seed: 1031}, set: {body/trunk/mass: '*1.35', actuator/.*/kp: '*0.6', actuator/.*/torque_limit: '*0.65', geom/.*/friction: 0.4, actuator/.*/delay: 0.035}}
  logs_6.4_mid: {terrain: {kind: logs, height_cm: 6.4, seed: 1040}, set: {body/trunk/mass: '*1.35', actuator/.*/kp: '*0.6', actuator/.*/torque_limit: '*0.65', geom/.*/friction: 0.4, actuator/.*/delay: 0.035}}
  logs_8.0_mid: {terrain: {kind: logs, height_cm: 8.0, seed: 1041}, set: {body/trunk/mass: '*1.35', actuator/.*/kp: '*0.6', actuator/.*/torque_limit: '*0.65', geom/.*/friction: 0.4, actuator/.*/delay: 0.035}}
  gap_6.4_mid: {terrain: {kind: gap, height_cm: 6.4, seed: 1050}, set: {body/trunk/mass: '*1.35', actuator/.*/kp: '*0.6', actuator/.*/torque_limit: '*0.65', geom/.*/friction: 0.4, actuator/.*/delay: 0.035}}
  gap_8.0_mid: {terrain: {kind: gap, height_cm: 8.0, seed: 1051}, set: {body/trunk/mass: '*1.35', actuator/.*/kp: '*0.6', actuator/.*/torque_limit: '*0.65', geom/.*/friction: 0.4, actuator/.*/delay: 0.035}}
  rocks_6.4_far: {terrain: {kind: rocks, height_cm: 6.4, seed: 1000}, set: {body/trunk/mass: '*1.5', actuator/.*/kp: '*0.5', actuator/.*/torque_limit: '*0.55', geom/.*/friction: 0.3, actuator/.*/delay: 0.038}}
  rocks_8.0_far: {terrain: {kind: rocks, height_cm: 8.0, seed: 1001}, set: {body/trunk/mass: '*1.5', actuator/.*/kp: '*0.5', actuator/.*/torque_limit: '*0.55', geom/.*/friction: 0.3, actuator/.*/delay: 0.038}}
  slope_6.4_far: {terrain: {kind: slope, height_cm: 6.4, seed: 1010}, set: {body/trunk/mass: '*1.5', actuator/.*/kp: '*0.5', actuator/.*/torque_limit: '*0.55', geom/.*/friction: 0.3, actuator/.*/delay: 0.038}}
  slope_8.0_far: {terrain: {kind: slope, height_cm: 8.0, seed: 1011}, set: {body/trunk/mass: '*1.5', actuator/.*/kp: '*0.5', actuator/.*/torque_limit: '*0.55', geom/.*/friction: 0.3, actuator/.*/delay: 0.038}}
  steps_6.4_far: {terrain: {kind: steps, height_cm: 6.4, seed: 1020}, set: {body/trunk/mass: '*1.5', actuator/.*/kp: '*0.5', actuator/.*/torque_limit: '*0.55', geom/.*/friction: 0.3, actuator/.*/delay: 0.038}}
  steps_8.0_far: {terrain: {kind: steps, height_cm: 8.0, seed: 1021}, set: {body/trunk/mass: '*1.5', actuator/.*/kp: '*0.5', actuator/.*/torque_limit: '*0.55', geom/.*/friction: 0.3, actuator/.*/delay: 0.038}}
  barrier_6.4_far: {terrain: {kind: barrier, height_cm: 6.4, seed: 1030}, set: {body/trunk/mass: '*1.5', actuator/.*/kp: '*0.5', actuator/.*/torque_limit: '*0.55', geom/.*/friction: 0.3, actuator/.*/delay: 0.038}}
  barrier_8.0_far: {terrain: {kind: barrier, height_cm: 8.0, seed: 1031}, set: {body/trunk/mass: '*1.5', actuator/.*/kp: '*0.5', actuator/.*/torque_limit: '*0.55', geom/.*/friction: 0.3, actuator/.*/delay: 0.038}}
  logs_6.4_far: {terrain: {kind: logs, height_cm: 6.4, seed: 1040}, set: {body/trunk/mass: '*1.5', actuator/.*/kp: '*0.5', actuator/.*/torque_limit: '*0.55', geom/.*/friction: 0.3, actuator/.*/delay: 0.038}}
  logs_8.0_far: {terrain: {kind: logs, height_cm: 8.0, seed: 1041}, set: {body/trunk/mass: '*1.5', actuator/.*/kp: '*0.5', actuator/.*/torque_limit: '*0.55', geom/.*/friction: 0.3, actuator/.*/delay: 0.038}}
  gap_6.4_far: {terrain: {kind: gap, height_cm: 6.4, seed: 1050}, set: {body/trunk/mass: '*1.5', actuator/.*/kp: '*0.5', actuator/.*/torque_limit: '*0.55', geom/.*/friction: 0.3, actuator/.*/delay: 0.038}}
  gap_8.0_far: {terrain: {kind: gap, height_cm: 8.0, seed: 1051}, set: {body/trunk/mass: '*1.5', actuator/.*/kp: '*0.5', actuator/.*/torque_limit: '*0.55', geom/.*/friction: 0.3, actuator/.*/delay: 0.038}}
