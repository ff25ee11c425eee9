# @package _global_
# s2r train preset=perceptive_crawl: the perceptive preset on the crawl on the map
# (task.gait_prior: terrain_crawl, one foot in the air at a time, the body over the other three)
# with joint offsets a third as large as the preset's (0.03 rad per unit, +-0.09 rad after the
# clip): room to balance and steer, too little to step without the prior. Seeds 0 / 1 / 2 at
# 925 iterations crossed 40 / 41 / 37 % of littledog_b, the best learned policies there
# (docs/results.md);
#   s2r train -m preset=perceptive_crawl seed=0,1,2 max_iterations=925 time_budget_s=5400
# The blind control is the same run with task.height_scan=false task.gait_prior=crawl (the
# same crawl on level ground: the crawl on the map reads the map itself). On the faster crawl
# of controller=terrain_crawl_fast: task.prior_planned_landing=true task.prior_hole_check=true
# task.prior_period_scale=0.8 task.prior_lift_scale=1.5 task.prior_stance_scale=0.9478 (seed 0:
# 39 %, 80 % of the 6.4 cm boards; below its scripted prior's 45 %: the policy shortens and lowers
# the steps that cross the gaps); preset=perceptive_crawl_fast adds the gait floors to it.
defaults:
  - /preset/perceptive

task:
  gait_prior: terrain_crawl
  action_scale: 0.03   # 0.1 rad per unit lets the policy shuffle on its own offsets and leave the crawl
