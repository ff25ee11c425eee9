# @package _global_
# s2r train preset=perceptive: a policy that sees the terrain (task.height_scan) and sets its
# swing height and stride (task.gait_actions), trained
# under wide DR with the perception errors (dr=perceptive) over the per-environment terrain
# curriculum (levels per board class), with periodic held-out checks,
# for up to 60 minutes on 2 cores. Resumable (resume=true run_dir=...); three seeds:
#   s2r train -m preset=perceptive seed=0,1,2
# The blind control is the same run with task.height_scan=false.
defaults:
  - override /dr: perceptive

task:
  # 15 s episodes on the 2 x 2 m training boards, commands of 5-15 cm/s: promotion (1 m)
  # needs 6.7 cm/s, crossing (1.4 m) 9.3 cm/s; at equal iterations the held-out checks
  # gave 10.4 / 8.3 % (it 250 / 500) against 4.2 / 2.1 % for 30 s episodes on 2.5 m
  # boards commanded 0-15 cm/s from rows 0-2 (docs/results.md)
  episode_s: 15.0
  command_vx_m_s: [0.05, 0.15]
  height_scan: true
  gait_actions: true   # swing height and stride from the policy: the prior's 2.5 cm lift stubs 6 cm steps
time_budget_s: 3600
heldout_target: ${robot.name}_b   # the robot's held-out target (configs/target/, generated for a new robot), every heldout_every chunks
max_iterations: 100000
