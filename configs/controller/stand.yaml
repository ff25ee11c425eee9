# Hold the nominal pose (transfer/controllers/stand.py): the baseline of any robot
_target_: transfer.controllers.stand.StandController
