# Development "A" boards: one seed (< 1000) of every class at the Phase I height, on the
# nominal robot. For tuning and for the demo's per-board tour; not held out.
name: littledog_a
robot: littledog
duration_s: 30.0
success_distance_m: null
board_size_m: [2.5, 1.0]
command_speed_cm_s: 10.0
perturbation: {xy_m: 0.02, yaw_rad: 0.1, joint_rad: 0.05}
members:
  flat: {}
  rough_3.0: {terrain: {kind: rough, height_cm: 3.0, seed: 0}}
  slope_4.8: {terrain: {kind: slope, height_cm: 4.8, seed: 0}}
  steps_4.8: {terrain: {kind: steps, height_cm: 4.8, seed: 0}}
  stairs_4.8: {terrain: {kind: stairs, height_cm: 4.8, seed: 0}}
  gap_4.8: {terrain: {kind: gap, height_cm: 4.8, seed: 0}}
  barrier_4.8: {terrain: {kind: barrier, height_cm: 4.8, seed: 0}}
  logs_4.8: {terrain: {kind: logs, height_cm: 4.8, seed: 0}}
  rocks_4.8: {terrain: {kind: rocks, height_cm: 4.8, seed: 0}}
