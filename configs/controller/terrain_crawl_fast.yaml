# The crawl on the map (terrain_crawl) at a faster cycle, a higher swing and a lower stance, its
# footholds where its plan lands each foot and never on a hole's floor: the one gait chosen on the
# development boards (target=littledog_dev) that crosses gaps. On littledog_b it crosses 45 % of
# the episodes against the 1 s crawl's 36 % (docs/results.md):
#   s2r eval controller=terrain_crawl_fast method=crawl_fast target=littledog_b episodes=10
defaults:
  - terrain_crawl
gait:
  period_s: 0.8          # no-slip speed 0.10 / (0.85 x 0.8) = 14.7 cm/s
  step_height_m: 0.06    # the gaps were crossed with a 6 cm swing only (benchmarks/feasibility.py)
  stance_scale: 1.09     # 2 cm more reach than at 1.15 for the step over a gap
planned_landing: true
hole_check: true
