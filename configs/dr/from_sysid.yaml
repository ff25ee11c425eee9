# @package _global_
# DR centred on an s2r sysid estimate (sysid/dr_term.py): one ParamTerm per identified Param,
# uniform, half-width `width` x its 95% interval's (at least `floor` x the value); Params the
# logs could not determine get their prior range (unidentified: prior) or none (nominal).
#   s2r dr show robot=littledog dr=from_sysid sysid_result=outputs/sysid/<run>/identified.yaml
#   s2r train dr=from_sysid sysid_result=PATH dr.identified.width=3
sysid_result: null
dr:
  identified:
    _target_: sysid.dr_term.IdentifiedTerm
    path: ${sysid_result}
    width: 2.0
    floor: 0.01
    unidentified: prior
