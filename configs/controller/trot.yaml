# LittleDog trot of SEEDS.md (transfer/controllers/trot.py): diagonal pairs, feet on
# half-ellipses, analytic leg IK, PD set-points at 100 Hz
_target_: transfer.controllers.trot.TrotController
gait:
  _target_: transfer.controllers.trot.TrotGait
  period_s: 0.3          # gait cycle [s]
  step_length_m: 0.025   # stride of each foot [m]
  step_height_m: 0.025   # swing lift [m]
  duty: 0.5              # stance fraction of the cycle
  ramp_s: 0.6            # stride ramps up from standing [s]
  level_gain: 1.0        # roll/pitch levelling of foot heights
  heading_gain: 3.0      # yaw correction by differential stride
