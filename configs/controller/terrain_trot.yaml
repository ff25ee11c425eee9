# The trot on a known map (transfer/controllers/terrain_trot.py): the trot of controller=trot
# whose feet follow the board's heights and swing over the ground ahead of them; the scripted
# feasibility check of the board classes (s2r eval controller=terrain_trot)
defaults:
  - trot
_target_: transfer.controllers.terrain_trot.TerrainTrotController
gait:
  level_gain: 0.0   # no roll/pitch levelling: fed back on the trunk's attitude at an edge it throws the trot (docs/results.md)
clearance_m: null   # extra lift over higher ground ahead [m]; null: 1.5 cm x leg / 15 cm
max_step_m: null    # the most a foot target moves for the terrain [m]; null: 0.8 of the stance height
planned_landing: false   # footholds where the gait's own plan lands each foot (true), or its stride plus the base's speed at lift-off
hole_check: false        # keep the feet off a hole's level floor (a gap) where a rim is within the footholds' reach
