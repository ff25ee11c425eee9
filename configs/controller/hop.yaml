# Energy-regulating hopping controller (transfer/controllers/hop.py)
_target_: transfer.controllers.hop.HopController
apex_height_m: 0.5
drift_m_s: 1.5
energy_gain: 20.0
