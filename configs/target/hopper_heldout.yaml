# The seed's held-out hopper terrain (SEEDS.md): a sine terrain from a draw of the random
# family that training never saw (seed 4242), 8 m long; plus stiffer/softer ground.
name: hopper_heldout
robot: hopper
duration_s: 4.0
success_distance_m: 5.0
command_speed_cm_s: 150.0
perturbation: {xy_m: 0.0, yaw_rad: 0.0, joint_rad: 0.0, slide_m: 0.05}
members:
  heldout_terrain: {terrain: {kind: sine, height_cm: 15.0, seed: 4242, size_m: [8.0, 1.0]}}
  heldout_soft: {terrain: {kind: sine, height_cm: 15.0, seed: 4242, size_m: [8.0, 1.0]}, set: {terrain/stiffness: 120.0}}
  heldout_stiff: {terrain: {kind: sine, height_cm: 15.0, seed: 4242, size_m: [8.0, 1.0]}, set: {terrain/stiffness: 320.0, terrain/damping: 8.0}}
