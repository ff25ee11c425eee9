# Low obstacles on the nominal robot: every obstacle class of the B boards at 2.5 and 4 cm
# (the prior's 2.5 cm lift and just above it), unseen board seeds (2000+; training boards use
# seeds < 1000, the B boards 1000-1053). Where a blind gait and one with the map part ways
# before the evaluation heights: s2r eval controller=terrain_trot target=littledog_low
name: littledog_low
robot: littledog
duration_s: 30.0
success_distance_m: null    # cross the board: start to 10 cm before its far edge
board_size_m: [2.5, 1.0]    # 1.5 m of obstacles after a 1 m flat start zone
command_speed_cm_s: 10.0
perturbation: {xy_m: 0.02, yaw_rad: 0.1, joint_rad: 0.05}
members:
  rocks_2.5: {terrain: {kind: rocks, height_cm: 2.5, seed: 2000}}
  rocks_4.0: {terrain: {kind: rocks, height_cm: 4.0, seed: 2001}}
  steps_2.5: {terrain: {kind: steps, height_cm: 2.5, seed: 2010}}
  steps_4.0: {terrain: {kind: steps, height_cm: 4.0, seed: 2011}}
  barrier_2.5: {terrain: {kind: barrier, height_cm: 2.5, seed: 2020}}
  barrier_4.0: {terrain: {kind: barrier, height_cm: 4.0, seed: 2021}}
  logs_2.5: {terrain: {kind: logs, height_cm: 2.5, seed: 2030}}
  logs_4.0: {terrain: {kind: logs, height_cm: 4.0, seed: 2031}}
  gap_2.5: {terrain: {kind: gap, height_cm: 2.5, seed: 2040}}
  gap_4.0: {terrain: {kind: gap, height_cm: 4.0, seed: 2041}}
