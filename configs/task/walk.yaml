# Velocity tracking for floating-base legged robots (transfer/tasks/walk.py: every reward,
# observation and termination is documented there)
_target_: transfer.tasks.walk.WalkTask
_convert_: all
command_vx_m_s: [0.0, 0.15]     # forward speed commands [m/s]
command_yaw_rad_s: [-0.3, 0.3]  # yaw-rate commands [rad/s]; with heading_gain > 0, the steering limit
resample_s: 5.0
episode_s: 10.0
action_scale: 0.1               # [rad] per unit action (residuals on the trot prior stay small)
action_clip: 3.0
tracking_sigma_m_s: 0.08
yaw_sigma_rad_s: 0.25
air_time_target_s: 0.1
clearance_target_m: 0.04        # the swing height over the ground rewards.foot_clearance asks for [m]
gait_prior: trot                # trot: residuals on the trot generator (transfer/tasks/gait_prior.py); terrain_trot: the trot on the map (feet follow the terrain, land on level ground, swing over it; with height_scan); terrain_crawl: the crawl on the map (one foot up at a time, the body over the other three); crawl: the same crawl on level ground (blind); none: from scratch
heading_gain: 1.0               # the yaw command is a heading [rad], steered at 1 rad/s per rad (0: yaw-rate commands)
command_heading_rad: [-0.5, 0.5]  # target headings, world frame (0: +x, along the boards)
gait_actions: false             # true: two more actions set the trot prior's swing height and stride
min_lift: 0.0                   # with gait_actions: the lowest swing, a fraction of the prior's (1: never below it)
min_stride: 0.0                 # with gait_actions: the shortest stride, a fraction of the prior's (1: never shorter)
gait_hold: false                # with gait_actions: read them once per half-cycle, at a pair's lift-off, and hold them through its swing (the crawl: its swing height once per quarter)
gait_action_scale: 1.0          # with gait_actions: gait units per unit of the policy's output, clipped to [-1, 1] after (1/action_clip: the whole output spans them)
prior_level_gain: 1.0           # the prior's roll/pitch levelling of its foot heights; 0: off (an actuator delay destabilizes it)
prior_stance_scale: 1.0         # the prior's stance height over robot.yaml's pose (LittleDog 1.09: the trunk 1.1 cm higher); the height reward follows it
prior_period_scale: 1.0         # the prior's cycle time over its own (the crawl's 1 s, the trot's 0.3 s, each x sqrt(leg / 15 cm))
prior_lift_scale: 1.0           # the prior's swing height over its own (the crawl's 4 cm, the trot's 2.5 cm, each x leg / 15 cm)
prior_planned_landing: false    # the prior on the map (terrain_trot, terrain_crawl) picks each foothold where its own plan lands the foot, not where its stride plus the base's speed at lift-off would
prior_hole_check: false         # the prior on the map keeps its feet off a hole's level floor (a gap) when a rim is within its footholds' reach
prior_speed_scale: 1.0          # the prior strides for the commanded speed times this (1: the command's)
tracking_cycles: 0.0            # > 0: the tracking rewards see the base velocity averaged over this many gait-prior cycles (a crawl's body stops within each); 0: the instantaneous
height_scan: false              # true: the policy sees the terrain around the base (transfer/height_scan.py, 17 x 11 points)
rewards:
  _target_: transfer.tasks.walk.WalkRewards
  tracking_lin_vel: 1.0
  tracking_yaw: 0.5
  lin_vel_z: -2.0
  ang_vel_xy: -0.05
  orientation: -2.0
  base_height: -20.0
  torques: -0.002
  action_rate: -0.005
  feet_air_time: 0.5
  foot_clearance: 0.0           # < 0: swing feet under clearance_target_m over their ground cost (a shuffle)
  termination: -5.0
