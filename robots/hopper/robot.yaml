# The seed's 1D hopper (SEEDS.md): m = 1 kg, ground k = 200 N/m, b = 5 N·s/m, dt = 2 ms.
name: hopper
description: 1D hopper on compliant ground (SEEDS.md), drifting at 1.5 m/s
model: hopper.xml
floating_base: false
base_body: body
timestep_s: 0.002            # explicit step of the seed [s]
control_decimation: 1          # the hop controller acts every 2 ms step (stance is short)
base_height_m: 0.5           # z0 of the seed's held-out rollout
nominal_pose: {z: 0.5}
feet: [foot]
ground:
  friction: 0.0              # frictionless: only the normal force acts (condim 1)
  stiffness_n_m: 200.0       # SEEDS.md
  damping_n_s_m: 5.0         # SEEDS.md
actuators:
  - joints: x                # drift servo: the controller moves its target at 1.5 m/s
    kind: pd
    kp: 2000.0
    kd: 200.0
    torque_limit_nm: 500.0   # a force [N] on a slide joint
    ctrl_range: [-1000.0, 1000.0]  # x set-point [m]: the slide is unlimited
    max_delay_s: 0.0
  - joints: z                # leg thrust [N], used by the hopping controller in stance
    kind: motor
    torque_limit_nm: 60.0
    max_delay_s: 0.0
fall_height_m: -1.0          # the hopper does not fall: it sinks into soft ground
