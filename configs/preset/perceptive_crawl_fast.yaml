# @package _global_
# s2r train preset=perceptive_crawl_fast: preset=perceptive_crawl on the faster crawl of
# controller=terrain_crawl_fast (0.8 s cycle, 6 cm swing, stance x1.09, footholds where its plan
# lands a foot and out of holes), its strides those of 1.2 times the command (a 10 cm/s command
# strides as the scripted crawl's 12 cm/s, with which it crosses the gaps) and the prior's
# swing and stride as the floors of the gait actions (without them the policy shortens and
# lowers the steps that cross a gap). At a750496 (a fall counted over the ground under the
# feet), seeds 0 / 1 / 2 at 925 iterations (54, 50 and 53 minutes on 2 cores) cross 56 / 55 / 60 %
# of littledog_b, 92 / 90 / 95 % of its 6.4 cm boards and 77 / 70 / 72 % of its 8.0 cm ones, with
# Phase II on all six classes (docs/results.md); the demo ships seed 0.
#   s2r train -m preset=perceptive_crawl_fast seed=0,1,2 max_iterations=925 time_budget_s=3600
# The blind control: task.height_scan=false task.gait_prior=crawl.
defaults:
  - /preset/perceptive_crawl

task:
  prior_planned_landing: true
  prior_hole_check: true
  prior_period_scale: 0.8
  prior_lift_scale: 1.5
  prior_stance_scale: 0.9478   # x1.09 over robot.yaml's stance: the crawl's own is x1.15
  min_lift: 1.0
  min_stride: 1.0
  prior_speed_scale: 1.2
