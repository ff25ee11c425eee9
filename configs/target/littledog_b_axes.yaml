# littledog_b_far's `mid` robot one axis at a time: littledog_b's six 6.4 cm boards (the same
# seeds) under trunk x1.35, kp x0.6, torque x0.65, friction 0.4 or a 35 ms delay alone, each
# past the wide DR's range (all-body mass x[0.7, 1.3], kp x[0.7, 1.3], torque x[0.8, 1.1],
# friction x[0.5, 1.5] of 1.0, delay [0, 30] ms). A screen for the axis on which the oracle
# could lead dr on the perceptive crawl base. Measured (seed 0, 5 episodes per member,
# docs/results.md): dr leads or ties the oracle on every axis, 27 / 29 / 27 / 22 / 28 of 30
# against 23 / 29 / 18 / 11 / 27 (heavy / soft / weak / slip / slow).
name: littledog_b_axes
robot: littledog
duration_s: 30.0
success_distance_m: null    # cross the board: start to 10 cm before its far edge
board_size_m: [2.5, 1.0]    # 1.5 m of obstacles after a 1 m flat start zone
command_speed_cm_s: 10.0
perturbation: {xy_m: 0.02, yaw_rad: 0.1, joint_rad: 0.05}
members:
  rocks_6.4_heavy: {terrain: {kind: rocks, height_cm: 6.4, seed: 1000}, set: {body/trunk/mass: '*1.35'}}
  slope_6.4_heavy: {terrain: {kind: slope, height_cm: 6.4, seed: 1010}, set: {body/trunk/mass: '*1.35'}}
  steps_6.4_heavy: {terrain: {kind: steps, height_cm: 6.4, seed: 1020}, set: {body/trunk/mass: '*1.35'}}
  barrier_6.4_heavy: {terrain: {kind: barrier, height_cm: 6.4, seed: 1030}, set: {body/trunk/mass: '*1.35'}}
  logs_6.4_heavy: {terrain: {kind: logs, height_cm: 6.4, seed: 1040}, set: {body/trunk/mass: '*1.35'}}
  gap_6.4_heavy: {terrain: {kind: gap, height_cm: 6.4, seed: 1050}, set: {body/trunk/mass: '*1.35'}}
  rocks_6.4_soft: {terrain: {kind: rocks, height_cm: 6.4, seed: 1000}, set: {actuator/.*/kp: '*0.6'}}
  slope_6.4_soft: {terrain: {kind: slope, height_cm: 6.4, seed: 1010}, set: {actuator/.*/kp: '*0.6'}}
  steps_6.4_soft: {terrain: {kind: steps, height_cm: 6.4, seed: 1020}, set: {actuator/.*/kp: '*0.6'}}
  barrier_6.4_soft: {terrain: {kind: barrier, height_cm: 6.4, seed: 1030}, set: {actuator/.*/kp: '*0.6'}}
  logs_6.4_soft: {terrain: {kind: logs, height_cm: 6.4, seed: 1040}, set: {actuator/.*/kp: '*0.6'}}
  gap_6.4_soft: {terrain: {kind: gap, height_cm: 6.4, seed: 1050}, set: {actuator/.*/kp: '*0.6'}}
  rocks_6.4_weak: {terrain: {kind: rocks, height_cm: 6.4, seed: 1000}, set: {actuator/.*/torque_limit: '*0.65'}}
  slope_6.4_weak: {terrain: {kind: slope, height_cm: 6.4, seed: 1010}, set: {actuator/.*/torque_limit: '*0.65'}}
  steps_6.4_weak: {terrain: {kind: steps, height_cm: 6.4, seed: 1020}, set: {actuator/.*/torque_limit: '*0.65'}}
  barrier_6.4_weak: {terrain: {kind: barrier, height_cm: 6.4, seed: 1030}, set: {actuator/.*/torque_limit: '*0.65'}}
  logs_6.4_weak: {terrain: {kind: logs, height_cm: 6.4, seed: 1040}, set: {actuator/.*/torque_limit: '*0.65'}}
  gap_6.4_weak: {terrain: {kind: gap, height_cm: 6.4, seed: 1050}, set: {actuator/.*/torque_limit: '*0.65'}}
  rocks_6.4_slip: {terrain: {kind: rocks, height_cm: 6.4, seed: 1000}, set: {geom/.*/friction: 0.4}}
  slope_6.4_slip: {terrain: {kind: slope, height_cm: 6.4, seed: 1010}, set: {geom/.*/friction: 0.4}}
  steps_6.4_slip: {terrain: {kind: steps, height_cm: 6.4, seed: 1020}, set: {geom/.*/friction: 0.4}}
  barrier_6.4_slip: {terrain: {kind: barrier, height_cm: 6.4, seed: 1030}, set: {geom/.*/friction: 0.4}}
  logs_6.4_slip: {terrain: {kind: logs, height_cm: 6.4, seed: 1040}, set: {geom/.*/friction: 0.4}}
  gap_6.4_slip: {terrain: {kind: gap, height_cm: 6.4, seed: 1050}, set: {geom/.*/friction: 0.4}}
  rocks_6.4_slow: {terrain: {kind: rocks, height_cm: 6.4, seed: 1000}, set: {actuator/.*/delay: 0.035}}
  slope_6.4_slow: {terrain: {kind: slope, height_cm: 6.4, seed: 1010}, set: {actuator/.*/delay: 0.035}}
  steps_6.4_slow: {terrain: {kind: steps, height_cm: 6.4, seed: 1020}, set: {actuator/.*/delay: 0.035}}
  barrier_6.4_slow: {terrain: {kind: barrier, height_cm: 6.4, seed: 1030}, set: {actuator/.*/delay: 0.035}}
  logs_6.4_slow: {terrain: {kind: logs, height_cm: 6.4, seed: 1040}, set: {actuator/.*/delay: 0.035}}
  gap_6.4_slow: {terrain: {kind: gap, height_cm: 6.4, seed: 1050}, set: {actuator/.*/delay: 0.035}}
