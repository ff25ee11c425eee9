# LittleDog's baseline: the open-loop trot of SEEDS.md (no speed feedback), sizes its own
defaults:
  - trot
gait:
  speed_gain: 0.0
