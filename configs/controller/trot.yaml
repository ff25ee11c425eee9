# The trot of transfer/controllers/trot.py for any legged robot: legs from the body graph,
# feet on half-ellipses, closed-form leg IK, PD set-points, strides and foot placement fed
# back on the base's velocity. A size left null scales with the leg: LittleDog's (15 cm
# legs) 2.5 cm stride and lift and 0.3 s cycle, times leg / 15 cm (the cycle times its
# square root).
_target_: transfer.controllers.trot.TrotController
gait:
  _target_: transfer.controllers.trot.TrotGait
  period_s: null         # gait cycle [s]
  step_length_m: null    # stride of each foot [m]
  step_height_m: null    # swing lift [m]
  duty: 0.5              # stance fraction of the cycle
  stance_scale: 1.0      # stance height (hip to foot) over robot.yaml's pose; > 1 stands taller, within the legs' reach
  ramp_s: 0.6            # stride ramps up from standing [s]
  level_gain: 1.0        # roll/pitch levelling of foot heights
  heading_gain: 3.0      # yaw correction by differential stride
  speed_gain: 1.0        # stride feedback on forward speed (0: open loop)
  placement_gain: 1.0    # foot placement on velocity error, Raibert-style (0: off)
