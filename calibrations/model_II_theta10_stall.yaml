# What static stall does model II need for the paper's theta_0 = 10 deg LCOs (Fig. 3)? (issue 19)
# The shipped polar (alpha_st 13 deg, the value the paper states from its static data) gives
# onset 20.5 and divergence 20.75 m/s against the paper's 14.0 and 16.25 (type 1). Fitted: the
# stall angle and the width of the stall of the parametric NACA 0012 polar (blade_sim.polar_fit),
# within what low-Reynolds-number data span (Re 5-15e4 here), to the type 1 speeds.
# Held out: the type 0 speeds at theta_0 = 10 deg, and the theta_0 = 5 deg type 1 band, which
# should not move (the blade does not stall there before it diverges).
calibration: model II theta_0 = 10 deg stall
blade: model_II
parameters:
  polar.stall_angle_deg: {bounds: [9.0, 13.0]}
  polar.stall_width_deg: {bounds: [1.0, 5.0]}
targets:
  - {quantity: stall_lco_onset, value: 14.0, sigma: 0.5, setting_angle_deg: 10.0,
     speeds: {start: 10.0, stop: 24.0, step: 0.5}, source: "paper Fig. 3, theory, type 1"}
  - {quantity: divergence_speed, value: 16.25, sigma: 0.5, setting_angle_deg: 10.0,
     speeds: {start: 10.0, stop: 24.0, step: 0.5}, source: "paper Fig. 3, theory, type 1"}
held_out:
  - {quantity: stall_lco_onset, value: 14.2, sigma: 0.5, setting_angle_deg: 10.0,
     geometric_nonlinearity: false, speeds: {start: 10.0, stop: 28.0, step: 0.5},
     source: "paper Fig. 3, theory, type 0"}
  - {quantity: divergence_speed, value: 17.3, sigma: 0.5, setting_angle_deg: 10.0,
     geometric_nonlinearity: false, speeds: {start: 10.0, stop: 28.0, step: 0.5},
     source: "paper Fig. 3, theory, type 0"}
  - {quantity: stall_lco_onset, value: 22.5, sigma: 0.5, setting_angle_deg: 5.0,
     speeds: {start: 20.0, stop: 26.0, step: 0.25}, source: "paper Fig. 3, theory, type 1"}
  - {quantity: divergence_speed, value: 23.2, sigma: 0.5, setting_angle_deg: 5.0,
     speeds: {start: 20.0, stop: 26.0, step: 0.25}, source: "paper Fig. 3, theory, type 1"}
starts: 3
