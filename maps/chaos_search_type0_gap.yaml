# The aperiodic and chaotic motion of Figs. 9-12 (issue 19): the paper names theta_0 = 0,
# phi_r(0) = 2 deg, U = 9.5 and 10.5 m/s. This map searches the neighbourhood: U 9-11 m/s x
# phi_r(0) 1-3 deg, model II with freeplay, type 0, stall on, phi_a = 1.5 deg read as
# the full dead space measured from the unloaded root (the one-sided gap: band 0 to 1.5 deg,
# half-width 0.75 deg centred on 0.75 deg). 16 s per trajectory, the last 10 s classified by the analyzer's classifier
# (periodic / period-n, quasi-periodic, chaotic, ...). Summary: docs/maps/chaos_search.md.
map: chaos search, type 0, one-sided gap reading
blade: model_II
overrides: {root.freeplay_half_width: 0.01308997, root.freeplay_centre: 0.01308997}
setting_angle_deg: 0.0
aerodynamics: {stall: true, geometric_nonlinearity: false}
axes:
  airspeed: {start: 9.0, stop: 11.0, step: 0.1}
  initial_root_pitch_deg: {start: 1.0, stop: 3.0, step: 0.1}
duration: 16.0
settle: 6.0
channel: root_pitch
batch_size: 21
