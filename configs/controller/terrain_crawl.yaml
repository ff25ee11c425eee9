# The crawl on a known map (transfer/controllers/terrain_crawl.py): one foot in the air at a
# time in the lateral sequence, the body shifted over the other three first, on the trot on
# the map's terrain-following feet, footholds and swing clearance (s2r eval
# controller=terrain_crawl; the feasibility check's statically stable motion family)
defaults:
  - terrain_trot
_target_: transfer.controllers.terrain_crawl.TerrainCrawlController
gait:
  period_s: 1.0          # a full cycle: four quarters, one swing each [s]
  step_length_m: 0.10    # stride of each foot [m]; no-slip speed 0.10 / (0.85 x 1.0) = 11.8 cm/s (the B robot walks 8.5 on flat ground)
  stance_scale: 1.15     # the tallest stance within the legs' reach (1.16): trunk and shins clear of barriers
  step_height_m: 0.04    # swing lift on top of the map's clearance [m]
  speed_gain: 0.0        # open loop: the body's sway is the crawl's, not an error
  placement_gain: 0.0
shift_fraction: 0.4      # share of each quarter with four feet down while the body moves [-]
shift_gain: 1.0          # onto the support triangle's centroid [-]
