# Excitation for system identification (transfer/excitation.py): a seeded multisine or
# chirp on every PD set-point around the nominal pose.
_target_: transfer.excitation.ExcitationController
signal: multisine      # multisine | chirp
amplitude_rad: 0.05    # peak set-point offset from the nominal pose [rad]; small when standing
band_hz: [0.5, 5.0]    # frequency band [Hz], below half the control rate
period_s: 10.0         # multisine period (frequency grid 1/period_s) or chirp sweep time [s]
components: 12         # multisine: sines per actuator, log-spaced over the band
ramp_s: 0.5            # amplitude ramps up from 0 over this time [s]
base: standing         # standing: on its feet | fixed: trunk welded in the air (no free joint)
seed: 0                # phases / sweep offsets, per (environment, actuator)
