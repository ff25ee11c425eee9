# Actuator effects no training distribution varies: DC-motor torque-speed saturation
# (MuJoCo's native dcmotor: tau <= K (V - K w) / R), delays of 10-30 ms, and extra joint
# friction, on flat ground and a rough board.
name: littledog_actuators
robot: littledog
duration_s: 20.0
success_distance_m: 1.2
command_speed_cm_s: 10.0
members:
  dcmotor: {actuators: {kind: dcmotor}}
  delay_10ms: {set: {actuator/.*/delay: 0.01}}
  delay_20ms: {set: {actuator/.*/delay: 0.02}}
  delay_30ms: {set: {actuator/.*/delay: 0.03}}
  dcmotor_friction: {actuators: {kind: dcmotor, frictionloss: 0.03}}
  friction: {actuators: {frictionloss: 0.03}}   # joint dry friction alone, 0.03 N·m (2-3 % of the torque limits)
  dcmotor_rough: {actuators: {kind: dcmotor}, terrain: {kind: rough, height_cm: 3.0, seed: 1900}}
