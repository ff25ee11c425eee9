# The unseen "B" boards of LittleDog (SEEDS.md): other seeds of every board class at the
# evaluation heights 6.4 / 8.0 / 10.5 / 11.7 cm, on a robot that is not the nominal one:
# weaker, slower actuators (kp x0.85, 10 ms delay), a heavier trunk (payload x1.15) and
# slicker ground (friction 0.7). Training boards use seeds < 1000.
name: littledog_b
robot: littledog
duration_s: 30.0
success_distance_m: null    # cross the board: start to 10 cm before its far edge
board_size_m: [2.5, 1.0]    # 1.5 m of obstacles after a 1 m flat start zone
command_speed_cm_s: 10.0
perturbation: {xy_m: 0.02, yaw_rad: 0.1, joint_rad: 0.05}
set:
  actuator/.*/kp: '*0.85'
  actuator/.*/delay: 0.01
  body/trunk/mass: '*1.15'
  geom/.*/friction: 0.7       # every geom: MuJoCo's contact friction is the max of the pair
members:
  rocks_6.4: {terrain: {kind: rocks, height_cm: 6.4, seed: 1000}}
  rocks_8.0: {terrain: {kind: rocks, height_cm: 8.0, seed: 1001}}
  rocks_10.5: {terrain: {kind: rocks, height_cm: 10.5, seed: 1002}}
  rocks_11.7: {terrain: {kind: rocks, height_cm: 11.7, seed: 1003}}
  slope_6.4: {terrain: {kind: slope, height_cm: 6.4, seed: 1010}}
  slope_8.0: {terrain: {kind: slope, height_cm: 8.0, seed: 1011}}
  slope_10.5: {terrain: {kind: slope, height_cm: 10.5, seed: 1012}}
  slope_11.7: {terrain: {kind: slope, height_cm: 11.7, seed: 1013}}
  steps_6.4: {terrain: {kind: steps, height_cm: 6.4, seed: 1020}}
  steps_8.0: {terrain: {kind: steps, height_cm: 8.0, seed: 1021}}
  steps_10.5: {terrain: {kind: steps, height_cm: 10.5, seed: 1022}}
  steps_11.7: {terrain: {kind: steps, height_cm: 11.7, seed: 1023}}
  barrier_6.4: {terrain: {kind: barrier, height_cm: 6.4, seed: 1030}}
  barrier_8.0: {terrain: {kind: barrier, height_cm: 8.0, seed: 1031}}
  barrier_10.5: {terrain: {kind: barrier, height_cm: 10.5, seed: 1032}}
  barrier_11.7: {terrain: {kind: barrier, height_cm: 11.7, seed: 1033}}
  logs_6.4: {terrain: {kind: logs, height_cm: 6.4, seed: 1040}}
  logs_8.0: {terrain: {kind: logs, height_cm: 8.0, seed: 1041}}
  logs_10.5: {terrain: {kind: logs, height_cm: 10.5, seed: 1042}}
  logs_11.7: {terrain: {kind: logs, height_cm: 11.7, seed: 1043}}
  gap_6.4: {terrain: {kind: gap, height_cm: 6.4, seed: 1050}}
  gap_8.0: {terrain: {kind: gap, height_cm: 8.0, seed: 1051}}
  gap_10.5: {terrain: {kind: gap, height_cm: 10.5, seed: 1052}}
  gap_11.7: {terrain: {kind: gap, height_cm: 11.7, seed: 1053}}
