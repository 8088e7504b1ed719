# Campaign 6: model I static deflections against the setting angle (paper Fig. 2).
campaign: Model I static deflections against theta_0
description: >
  Model I (cantilever, clamped root), nonlinear static aerodynamics (stall on), type 1. The
  setting angle is stepped from 0 to 12 deg at U = 18.03 and 25.5 m/s; each point's mean tip
  flap, lag and elastic twist is set against the model's static equilibrium (Newton-Raphson,
  blade_sim.statics) and the paper's Fig. 2.
blade: model_I
aerodynamics: {stall: true, geometric_nonlinearity: true}
sample_rate: 1000
mode: fast
rate_factor: 4.0
tunnel: {ramp_rate: 20.0}
safety: {twist_limit_deg: 40.0, on_abort: continue}
analysis: {reference_channel: tip_flap, lco_window: 3.0, min_dwell: 1.0,
           channels: [tip_flap, tip_lag, tip_elastic_twist, tip_twist]}
theory: statics
points:
  - {airspeed: 18.03, dwell: 3.0, setting_angle_deg: 0.0}
  - {airspeed: 18.03, dwell: 3.0, setting_angle_deg: 3.0}
  - {airspeed: 18.03, dwell: 3.0, setting_angle_deg: 6.0}
  - {airspeed: 18.03, dwell: 3.0, setting_angle_deg: 9.0}
  - {airspeed: 18.03, dwell: 3.0, setting_angle_deg: 12.0}
  - {airspeed: 25.5, dwell: 3.0, setting_angle_deg: 0.0}
  - {airspeed: 25.5, dwell: 3.0, setting_angle_deg: 3.0}
  - {airspeed: 25.5, dwell: 3.0, setting_angle_deg: 6.0}
  - {airspeed: 25.5, dwell: 3.0, setting_angle_deg: 9.0}
  - {airspeed: 25.5, dwell: 3.0, setting_angle_deg: 12.0}
paper:
  statics:
    quantity: tip deflections against theta_0 (Fig. 2)
    ours: "—"
    theory: linear in theta_0 for flap and lag; twist most sensitive to the nonlinear model
    test: agree with the nonlinear theory
