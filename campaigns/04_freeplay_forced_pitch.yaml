# Campaign 4: forced pitch response with freeplay (paper Fig. 14).
campaign: Freeplay forced response at 4.3 Hz
description: >
  Model II with freeplay phi_a = 1.5 deg (full gap, half-width 0.75 deg), theta_0 = 5 deg,
  U = 9 m/s, zero initial conditions (the blade starts at rest with the tunnel already at
  9 m/s: ramping the tunnel up from still air leaves it pressed on a band edge, and the
  freeplay limit cycle never starts), pitch cam theta_c = 1 deg at 4.3 Hz. The paper's flap PSD
  shows the excitation line at 4.3 Hz and a dominant freeplay limit-cycle component at 11.8 Hz
  (theory) / 11.25 Hz (test). Fast mode asks for 2x: with the gap opening every cycle the
  freeplay event location (in Python) makes the simulator CPU-bound near 2x.
blade: model_II
setting_angle_deg: 5.0
root: {freeplay_half_width_deg: 0.75}
aerodynamics: {stall: true, geometric_nonlinearity: true}
sample_rate: 1000
mode: fast
rate_factor: 2.0
tunnel: {ramp_rate: 10.0, initial_airspeed: 9.0}   # zero initial conditions at 9 m/s
safety: {twist_limit_deg: 40.0, on_abort: continue}
analysis: {reference_channel: tip_flap, lco_window: 10.0}
points:
  - airspeed: 9.0
    dwell: 16.0
    excitation: {type: sine, channel: cam_pitch, amplitude_deg: 1.0, frequency: 4.3, start: 0.5,
                 ramp: 0.5}
paper:
  psd_peaks:
    quantity: flap PSD peaks [Hz]
    ours: "psd_peaks:tip_flap"
    theory: 4.3 and 11.8 Hz (dominant)
    test: 4.3 and 11.25 Hz
