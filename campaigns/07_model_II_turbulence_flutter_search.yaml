# Campaign 7: model II flutter search on tunnel turbulence alone (no plucks).
# The blade is buffeted by 0.5 % Dryden turbulence; at each airspeed the analyzer identifies
# the modes output-only (SSI-cov) from 118 s of random response, tracks them and predicts the
# flutter speed (Zimmerman-Weissenburger), as a flutter test does between excitations.
# Type 0 geometry: with type 1 the buffeted blade jumped out of its stable equilibrium at
# 24 m/s after 68 s (a finite-amplitude instability below the linear flutter speed, caught by
# the safety interlock), which is not what this campaign is about.
campaign: Model II turbulence-only flutter search
description: >
  Model II (spring root, theta_0 = 0), attached-flow ONERA strips, type 0 geometry, 0.5 %
  Dryden tunnel turbulence (L_u = 0.2 m). No excitation: output-only modal identification of
  the turbulence response at 15 to 25 m/s, mode tracking and flutter prediction.
blade: model_II
setting_angle_deg: 0.0
aerodynamics: {stall: false, geometric_nonlinearity: false}
sample_rate: 1000
mode: fast
rate_factor: 10
tunnel:
  ramp_rate: 10.0
  turbulence: {intensity: 0.005, length_scale: 0.2, seed: 1}
# a flutter search steps up until the interlock trips at the boundary: its expected end
safety: {twist_limit_deg: 8.0, tip_deflection_limit_mm: 100, on_abort: stop, abort_expected: true}
analysis: {reference_channel: tip_twist, flutter_margin: 0.05}
theory: flutter
points:
  - airspeeds: [15, 17, 19, 21, 23, 24, 25]
    dwell: 120.0
    excitation: {type: none}
paper:
  theory_flutter_speed: 25.7
  test_flutter_speed: 28.51
  theory_flutter_frequency: 15.8
