# LittleDog trot (transfer/controllers/trot.py); placeholder until gait tuned
_target_: transfer.controllers.trot.TrotController
