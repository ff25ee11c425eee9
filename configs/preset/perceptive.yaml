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
  episode_s: 30.0      # the held-out episode: promotion (1.25 m) needs 4.2 cm/s, crossing (1.9 m) 6.3 cm/s
  height_scan: true
  gait_actions: true   # swing height and stride from the policy: the prior's 2.5 cm lift stubs 6 cm steps
time_budget_s: 3600
heldout_target: ${robot.name}_b   # the robot's held-out target (configs/target/, generated for a new robot), every heldout_every chunks
max_iterations: 100000
