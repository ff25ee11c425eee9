# The margin of the torque limit: LittleDog with every actuator's torque limit x0.60 down to
# x0.50 in steps of 0.02, everything else nominal, flat ground; the wide DR spans x[0.8, 1.1].
# On littledog_sag (steps of 0.05) the older perceptive base's methods separated on one step
# only: at x0.60 dr still walked (10.9 cm/s), at x0.55 it slowed under the success line (5.4
# cm/s) where the oracle kept 8.0 cm/s, and at x0.50 no method walked. This family puts every
# member inside that margin, to ask whether knowing the Params (the oracle) or estimating them
# (adaptive) keeps a walk where dr loses it. Written from those older results, before any
# evaluation of this family; the policies of preset=perceptive_crawl_fast test it, and on that
# crawl every method crosses every member (seed 0: 60 of 60 each, docs/results.md): the crawl
# asks far less torque than the trot, so this margin can only test a gait that asks as much.
name: littledog_margin
robot: littledog
duration_s: 20.0
success_distance_m: 1.2     # 6 cm/s on average at the 10 cm/s command, without a fall
command_speed_cm_s: 10.0
perturbation: {xy_m: 0.02, yaw_rad: 0.1, joint_rad: 0.05}
members:
  tau0.60: {set: {actuator/.*/torque_limit: '*0.60'}}
  tau0.58: {set: {actuator/.*/torque_limit: '*0.58'}}
  tau0.56: {set: {actuator/.*/torque_limit: '*0.56'}}
  tau0.54: {set: {actuator/.*/torque_limit: '*0.54'}}
  tau0.52: {set: {actuator/.*/torque_limit: '*0.52'}}
  tau0.50: {set: {actuator/.*/torque_limit: '*0.50'}}
