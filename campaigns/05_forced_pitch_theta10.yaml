# Campaign 5: forced pitch response at a large setting angle (paper Figs. 5-7).
campaign: Forced pitch response at theta_0 = 10 deg
description: >
  Model II (no freeplay), theta_0 = 10 deg, ONERA stall on, U = 10.6 m/s, pitch cam
  theta_c = 0.5 deg at 14.5 Hz: the time history, the phase plane and the spectrum of the tip
  motion (Figs. 5-7; periodic, dominated by the excitation frequency).
blade: model_II
setting_angle_deg: 10.0
aerodynamics: {stall: true, geometric_nonlinearity: true}
sample_rate: 1000
mode: fast
rate_factor: 5.0
tunnel: {ramp_rate: 10.0}
safety: {twist_limit_deg: 40.0, on_abort: continue}
analysis: {reference_channel: tip_twist, lco_window: 6.0}
points:
  - airspeed: 10.6
    dwell: 10.0
    excitation: {type: sine, channel: cam_pitch, amplitude_deg: 0.5, frequency: 14.5, start: 0.5,
                 ramp: 0.5}
paper:
  psd_peaks:
    quantity: tip-twist PSD peaks [Hz]
    ours: "psd_peaks:tip_twist"
    theory: 14.5 Hz dominant (periodic forced response)
    test: 14.5 Hz dominant
