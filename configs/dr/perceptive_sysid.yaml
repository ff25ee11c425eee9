# @package _global_
# The perceptive DR around an s2r sysid estimate: from_sysid's identified Params with the
# perception errors and terrain curriculum of dr=perceptive (dr/perception.yaml), for the
# sysid method on the perceptive base:
#   s2r train preset=perceptive dr=perceptive_sysid sysid_result=outputs/sysid/<run>/identified.yaml
defaults:
  - from_sysid
  - perception@dr
  - _self_
