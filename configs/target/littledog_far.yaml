# Far extrapolation: LittleDog with Params a full training width or more beyond the ranges
# of the littledog DR (about twice littledog_extrap's distance), where a policy that only
# saw the training ranges has to extrapolate and knowing the Params (the oracle) or
# inferring them (adaptive) can pay. Training ranges (configs/dr/littledog.yaml): trunk
# mass x[0.9, 1.25], CoM +-1.5 cm, friction [0.5, 1.25], kp x[0.8, 1.2], kd x[0.7, 1.3],
# torque limit x[0.85, 1.05], delay [0, 20] ms. Flat ground; s2r adapt eval compares the
# methods on it.
name: littledog_far
robot: littledog
duration_s: 20.0
success_distance_m: 1.2     # 6 cm/s on average at the 10 cm/s command, without a fall
command_speed_cm_s: 10.0
perturbation: {xy_m: 0.02, yaw_rad: 0.1, joint_rad: 0.05}
members:
  heavy_1.7: {set: {body/trunk/mass: '*1.7'}}
  light_0.55: {set: {body/trunk/mass: '*0.55'}}
  payload_front_4.5cm: {set: {body/trunk/mass: '*1.4', body/trunk/com: [0.045, 0.0, 0.0]}}
  slippery_0.25: {set: {geom/.*/friction: 0.25}}   # every geom: contact friction is the max of the pair
  kp_0.4: {set: {actuator/.*/kp: '*0.4'}}
  kp_1.6: {set: {actuator/.*/kp: '*1.6'}}
  kd_0.2: {set: {actuator/.*/kd: '*0.2'}}
  torque_0.55: {set: {actuator/.*/torque_limit: '*0.55'}}
  delay_38ms: {set: {actuator/.*/delay: 0.038}}   # the robot's delay buffer holds 40 ms
  combo: {set: {body/trunk/mass: '*1.5', actuator/.*/kp: '*0.6', geom/.*/friction: 0.3, actuator/.*/delay: 0.03}}
  combo_weak: {set: {actuator/.*/kp: '*0.55', actuator/.*/torque_limit: '*0.65', body/trunk/mass: '*1.3'}}
