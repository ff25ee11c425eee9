# littledog_b's 6.4 and 8.0 cm boards (the same seeds) under the corner of the wide DR, inside
# every range: trunk x1.3, kp x0.7, torque x0.8, friction 0.5, 30 ms together, where the
# oracle is told Params it trained on (|u| <= 1) and dr meets its hardest draw. Measured
# (seed 0, 5 episodes per member, docs/results.md): adaptive / dr / oracle 37 / 36 / 37 of 60.
name: littledog_b_edge
robot: littledog
duration_s: 30.0
success_distance_m: null    # cross the board: start to 10 cm before its far edge
board_size_m: [2.5, 1.0]    # 1.5 m of obstacles after a 1 m flat start zone
command_speed_cm_s: 10.0
perturbation: {xy_m: 0.02, yaw_rad: 0.1, joint_rad: 0.05}
set:                        # the corner of the wide DR, every member
  body/trunk/mass: '*1.3'
  actuator/.*/kp: '*0.7'
  actuator/.*/torque_limit: '*0.8'
  geom/.*/friction: 0.5
  actuator/.*/delay: 0.030
members:
  rocks_6.4_edge: {terrain: {kind: rocks, height_cm: 6.4, seed: 1000}}
  slope_6.4_edge: {terrain: {kind: slope, height_cm: 6.4, seed: 1010}}
  steps_6.4_edge: {terrain: {kind: steps, height_cm: 6.4, seed: 1020}}
  barrier_6.4_edge: {terrain: {kind: barrier, height_cm: 6.4, seed: 1030}}
  logs_6.4_edge: {terrain: {kind: logs, height_cm: 6.4, seed: 1040}}
  gap_6.4_edge: {terrain: {kind: gap, height_cm: 6.4, seed: 1050}}
  rocks_8.0_edge: {terrain: {kind: rocks, height_cm: 8.0, seed: 1001}}
  slope_8.0_edge: {terrain: {kind: slope, height_cm: 8.0, seed: 1011}}
  steps_8.0_edge: {terrain: {kind: steps, height_cm: 8.0, seed: 1021}}
  barrier_8.0_edge: {terrain: {kind: barrier, height_cm: 8.0, seed: 1031}}
  logs_8.0_edge: {terrain: {kind: logs, height_cm: 8.0, seed: 1041}}
  gap_8.0_edge: {terrain: {kind: gap, height_cm: 8.0, seed: 1051}}
