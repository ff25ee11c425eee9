# @package _global_
# s2r train preset=perceptive: a policy that sees the terrain (task.height_scan) and sets its
# swing height and stride (task.gait_actions) on the trot on the map (task.gait_prior:
# terrain_trot, without its roll/pitch levelling), trained under wide DR with the perception
# errors (dr=perceptive) over the per-environment terrain curriculum (levels per board
# class, an environment promoted only when it crosses its board), with periodic held-out
# checks, for up to 60 minutes on 2 cores. Resumable (resume=true run_dir=...); three seeds:
#   s2r train -m preset=perceptive seed=0,1,2
# The blind control is the same run with task.height_scan=false task.gait_prior=trot (the
# trot on the map reads the map itself).
defaults:
  - override /dr: perceptive

task:
  # 15 s episodes on the 2 x 2 m training boards; crossing the 1.4 m course takes 9.3 cm/s,
  # so the commands are 10-15 cm/s (the held-out command is 10 cm/s). With promotion on
  # crossing, three seeds at 925 iterations crossed 201 of 720 littledog_b episodes (32 / 31
  # / 20 % by seed) against 143 (17 / 20 / 23 %) with the anchors' promotion at half the
  # board and 5-15 cm/s, Fisher p 4e-4; the full 60 minutes in one run (seed 0, 1350 iterations) 36 %
  # (docs/results.md)
  episode_s: 15.0
  command_vx_m_s: [0.10, 0.15]
  height_scan: true
  gait_actions: true   # swing height and stride from the policy: the prior's 2.5 cm lift stubs 6 cm steps
  gait_prior: terrain_trot
  prior_level_gain: 0.0   # the levelling, fed back on the trunk's attitude, throws the trot at edges
dr:
  terrain_levels:
    promote_fraction: null   # promoted on crossing: past half a board the hind feet still face the obstacle
time_budget_s: 3600
heldout_target: ${robot.name}_b   # the robot's held-out target (configs/target/, generated for a new robot), every heldout_every chunks
max_iterations: 100000
