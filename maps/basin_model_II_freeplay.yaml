# Basin / regime map over the initial disturbance and the airspeed (Figs. 8-12: "phi_r(0) = 1 deg
# decays, 2 deg gives an LCO"): model II with freeplay, theta_0 = 0, type 1, stall on, phi_a
# read as the full dead space (half-width 0.75 deg). 8 s per trajectory, the last 4 s classified.
map: model II freeplay basin (phi_r(0) x U)
blade: model_II
overrides: {root.freeplay_half_width: 0.01308997}
setting_angle_deg: 0.0
aerodynamics: {stall: true, geometric_nonlinearity: true}
axes:
  airspeed: {start: 8.0, stop: 13.0, step: 0.25}
  initial_root_pitch_deg: {start: 0.25, stop: 4.0, step: 0.25}
duration: 8.0
settle: 4.0
channel: root_pitch
batch_size: 16
