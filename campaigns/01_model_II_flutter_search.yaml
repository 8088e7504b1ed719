# Campaign 1: model II linear flutter search (Tang & Dowell 1993, Case A).
# A 1° pluck of the root at each airspeed; the analyzer identifies the modes of each decay,
# tracks them, and predicts the flutter speed as the tunnel steps up. Above flutter the
# response grows until the safety interlock trips (pitch limit), which ends the campaign.
campaign: Model II linear flutter search
description: >
  Model II (spring root, theta_0 = 0), attached-flow ONERA strips (Case A), type 1 geometric
  nonlinearity. A 1 deg pluck at each airspeed from 10 to 27 m/s; modal identification of each
  decay, Zimmerman-Weissenburger flutter prediction as the speed rises, and the safety abort
  at the flutter boundary (paper: 25.7 m/s theory, 28.51 m/s test).
blade: model_II
setting_angle_deg: 0.0
aerodynamics: {stall: false, geometric_nonlinearity: true}
sample_rate: 1000
mode: fast
rate_factor: 5.0
tunnel: {ramp_rate: 10.0}
# a flutter search steps up until the interlock trips at the boundary: its expected end
safety: {twist_limit_deg: 8.0, tip_deflection_limit_mm: 100, on_abort: stop, abort_expected: true}
analysis: {reference_channel: tip_twist, flutter_margin: 0.15}
theory: flutter
points:
  - airspeeds: [10, 12, 14, 16, 18, 20, 22, 23, 24, 25]
    dwell: 3.0
    excitation: {type: pluck, amplitude_deg: 1.0, start: 0.5}
  - airspeeds: [26, 27]
    dwell: 6.0
    excitation: {type: pluck, amplitude_deg: 1.0, start: 0.5}
paper:
  theory_flutter_speed: 25.7
  test_flutter_speed: 28.51
  theory_flutter_frequency: 15.8
