# Development boards: littledog_b's classes, heights and robot (kp x0.85, 10 ms delay, trunk
# x1.15, friction 0.7) on training seeds (5xx < 1000), for choosing a gait, a prior or a
# controller's options without looking at the held-out B boards. Not held out.
name: littledog_dev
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
  rocks_6.4: {terrain: {kind: rocks, height_cm: 6.4, seed: 500}}
  rocks_8.0: {terrain: {kind: rocks, height_cm: 8.0, seed: 501}}
  rocks_10.5: {terrain: {kind: rocks, height_cm: 10.5, seed: 502}}
  rocks_11.7: {terrain: {kind: rocks, height_cm: 11.7, seed: 503}}
  slope_6.4: {terrain: {kind: slope, height_cm: 6.4, seed: 510}}
  slope_8.0: {terrain: {kind: slope, height_cm: 8.0, seed: 511}}
  slope_10.5: {terrain: {kind: slope, height_cm: 10.5, seed: 512}}
  slope_11.7: {terrain: {kind: slope, height_cm: 11.7, seed: 513}}
  steps_6.4: {terrain: {kind: steps, height_cm: 6.4, seed: 520}}
  steps_8.0: {terrain: {kind: steps, height_cm: 8.0, seed: 521}}
  steps_10.5: {terrain: {kind: steps, height_cm: 10.5, seed: 522}}
  steps_11.7: {terrain: {kind: steps, height_cm: 11.7, seed: 523}}
  barrier_6.4: {terrain: {kind: barrier, height_cm: 6.4, seed: 530}}
  barrier_8.0: {terrain: {kind: barrier, height_cm: 8.0, seed: 531}}
  barrier_10.5: {terrain: {kind: barrier, height_cm: 10.5, seed: 532}}
  barrier_11.7: {terrain: {kind: barrier, height_cm: 11.7, seed: 533}}
  logs_6.4: {terrain: {kind: logs, height_cm: 6.4, seed: 540}}
  logs_8.0: {terrain: {kind: logs, height_cm: 8.0, seed: 541}}
  logs_10.5: {terrain: {kind: logs, height_cm: 10.5, seed: 542}}
  logs_11.7: {terrain: {kind: logs, height_cm: 11.7, seed: 543}}
  gap_6.4: {terrain: {kind: gap, height_cm: 6.4, seed: 550}}
  gap_8.0: {terrain: {kind: gap, height_cm: 8.0, seed: 551}}
  gap_10.5: {terrain: {kind: gap, height_cm: 10.5, seed: 552}}
  gap_11.7: {terrain: {kind: gap, height_cm: 11.7, seed: 553}}
