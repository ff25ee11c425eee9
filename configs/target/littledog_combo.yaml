# Combined shifts beyond the training ranges: the 2^4 grid around littledog_far's `combo`
# member, where knowing the Params paid there (oracle 100 % against dr 0 %, docs/results.md)
# while single-Param shifts of the same distance did not separate the methods. Each member
# is heavier, weaker, slipperier and slower than any training draw, at two distances per
# axis: trunk mass x1.35 or x1.5 (training x[0.9, 1.25]), kp x0.7 or x0.6 (x[0.8, 1.2]),
# friction 0.4 or 0.3 ([0.5, 1.25]), delay 25 or 30 ms ([0, 20] ms). Written before it was
# evaluated; flat ground; s2r adapt eval compares the methods on it.
name: littledog_combo
robot: littledog
duration_s: 20.0
success_distance_m: 1.2     # 6 cm/s on average at the 10 cm/s command, without a fall
command_speed_cm_s: 10.0
perturbation: {xy_m: 0.02, yaw_rad: 0.1, joint_rad: 0.05}
members:
  m1.35_kp0.7_mu0.4_d25: {set: {body/trunk/mass: '*1.35', actuator/.*/kp: '*0.7', geom/.*/friction: 0.4, actuator/.*/delay: 0.025}}
  m1.35_kp0.7_mu0.4_d30: {set: {body/trunk/mass: '*1.35', actuator/.*/kp: '*0.7', geom/.*/friction: 0.4, actuator/.*/delay: 0.030}}
  m1.35_kp0.7_mu0.3_d25: {set: {body/trunk/mass: '*1.35', actuator/.*/kp: '*0.7', geom/.*/friction: 0.3, actuator/.*/delay: 0.025}}
  m1.35_kp0.7_mu0.3_d30: {set: {body/trunk/mass: '*1.35', actuator/.*/kp: '*0.7', geom/.*/friction: 0.3, actuator/.*/delay: 0.030}}
  m1.35_kp0.6_mu0.4_d25: {set: {body/trunk/mass: '*1.35', actuator/.*/kp: '*0.6', geom/.*/friction: 0.4, actuator/.*/delay: 0.025}}
  m1.35_kp0.6_mu0.4_d30: {set: {body/trunk/mass: '*1.35', actuator/.*/kp: '*0.6', geom/.*/friction: 0.4, actuator/.*/delay: 0.030}}
  m1.35_kp0.6_mu0.3_d25: {set: {body/trunk/mass: '*1.35', actuator/.*/kp: '*0.6', geom/.*/friction: 0.3, actuator/.*/delay: 0.025}}
  m1.35_kp0.6_mu0.3_d30: {set: {body/trunk/mass: '*1.35', actuator/.*/kp: '*0.6', geom/.*/friction: 0.3, actuator/.*/delay: 0.030}}
  m1.5_kp0.7_mu0.4_d25: {set: {body/trunk/mass: '*1.5', actuator/.*/kp: '*0.7', geom/.*/friction: 0.4, actuator/.*/delay: 0.025}}
  m1.5_kp0.7_mu0.4_d30: {set: {body/trunk/mass: '*1.5', actuator/.*/kp: '*0.7', geom/.*/friction: 0.4, actuator/.*/delay: 0.030}}
  m1.5_kp0.7_mu0.3_d25: {set: {body/trunk/mass: '*1.5', actuator/.*/kp: '*0.7', geom/.*/friction: 0.3, actuator/.*/delay: 0.025}}
  m1.5_kp0.7_mu0.3_d30: {set: {body/trunk/mass: '*1.5', actuator/.*/kp: '*0.7', geom/.*/friction: 0.3, actuator/.*/delay: 0.030}}
  m1.5_kp0.6_mu0.4_d25: {set: {body/trunk/mass: '*1.5', actuator/.*/kp: '*0.6', geom/.*/friction: 0.4, actuator/.*/delay: 0.025}}
  m1.5_kp0.6_mu0.4_d30: {set: {body/trunk/mass: '*1.5', actuator/.*/kp: '*0.6', geom/.*/friction: 0.4, actuator/.*/delay: 0.030}}
  m1.5_kp0.6_mu0.3_d25: {set: {body/trunk/mass: '*1.5', actuator/.*/kp: '*0.6', geom/.*/friction: 0.3, actuator/.*/delay: 0.025}}
  m1.5_kp0.6_mu0.3_d30: {set: {body/trunk/mass: '*1.5', actuator/.*/kp: '*0.6', geom/.*/friction: 0.3, actuator/.*/delay: 0.030}}
