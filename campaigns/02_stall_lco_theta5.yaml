# Campaign 2: stall flutter / LCO at θ₀ = 5° (Case B, full ONERA model with stall), type 1.
campaign: Stall LCO at theta_0 = 5 deg
description: >
  Model II, theta_0 = 5 deg, ONERA stall on, type 1 geometric nonlinearity. A 1 deg pluck at each
  airspeed from 18 to 24 m/s, 8 s per point: below the onset the disturbance decays, above it the
  blade settles into a stall limit cycle (paper: LCO onset 22.5 m/s in theory, LCO observed in the
  test from 20.25 to 22 m/s). The safety interlock (40 deg twist) takes over if the motion diverges.
blade: model_II
setting_angle_deg: 5.0
aerodynamics: {stall: true, geometric_nonlinearity: true}
sample_rate: 1000
mode: fast
rate_factor: 5.0
tunnel: {ramp_rate: 10.0}
safety: {twist_limit_deg: 40.0, tip_deflection_limit_mm: 250, on_abort: continue}
analysis: {reference_channel: tip_twist, lco_window: 5.0}
points:
  - airspeeds: [18, 19, 20, 21, 22, 22.5, 23, 23.5, 24]
    dwell: 8.0
    excitation: {type: pluck, amplitude_deg: 1.0, start: 0.5}
paper:
  lco_onset:
    quantity: LCO onset airspeed
    ours: lco_onset
    theory: 22.5 m/s
    test: LCO observed 20.25-22 m/s
  motions:
    quantity: motion per point
    ours: motions
    theory: decaying below 22.5 m/s, LCO above
    test: —
