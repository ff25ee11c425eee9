# LittleDog (DARPA Learning Locomotion); figures from /work/shared/SEEDS.md, estimates
# marked as such.  Format: robots/meta.py.
name: littledog
model: littledog.xml
description: >-
  Boston Dynamics LittleDog as in the Stanford learning-and-replanning paper: about 3 kg,
  40 cm body, 15 cm legs, 3 joints per leg, PD joint control at 500 Hz with set-points
  at 100 Hz.
floating_base: true
base_body: trunk
timestep_s: 0.002           # PD at 500 Hz (published)
control_decimation: 5       # set-points at 100 Hz (published)
# trunk height with the nominal pose: 2 x 0.075 cos(0.6) + 0.01 foot radius = 0.1338 m
base_height_m: 0.134
feet: [FL_foot, FR_foot, HL_foot, HR_foot]
nominal_pose: {".*_hip_abd": 0.0, ".*_hip_flex": 0.6, ".*_knee": -1.2}
ground: {friction: 1.0}
# Torque limits are published (hips 1.47, knee 1.02 N·m).  ESTIMATES:
#  - armature 5e-4 kg·m²: rotor inertia of a ~17 mm DC motor (~1e-7 kg·m²) times a gear
#    ratio squared of ~70²;
#  - velocity limit 15 rad/s: ~10,000 rpm no-load over a ~70:1 gearbox;
#  - damping 0.01 N·m·s/rad: gearbox viscous friction, small next to kd;
#  - kp, kd: tuned in simulation so the stance legs hold the 3 kg body within a few
#    degrees and the trot tracks its ellipses (see transfer/controllers/trot.py).
actuators:
  - joints: ".*_hip_abd"
    kind: pd
    kp: 12.0
    kd: 0.2
    torque_limit_nm: 1.47
    velocity_limit_rad_s: 15.0
    armature: 0.0005
    damping: 0.01
  - joints: ".*_hip_flex"
    kind: pd
    kp: 12.0
    kd: 0.2
    torque_limit_nm: 1.47
    velocity_limit_rad_s: 15.0
    armature: 0.0005
    damping: 0.01
  - joints: ".*_knee"
    kind: pd
    kp: 12.0
    kd: 0.2
    torque_limit_nm: 1.02
    velocity_limit_rad_s: 15.0
    armature: 0.0005
    damping: 0.01
