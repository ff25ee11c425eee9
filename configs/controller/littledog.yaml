# LittleDog's baseline: the open-loop trot of SEEDS.md (no speed or placement feedback), sizes its own
defaults:
  - trot
gait:
  speed_gain: 0.0
  placement_gain: 0.0
