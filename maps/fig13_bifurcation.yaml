# Fig. 13-style bifurcation diagram: model II with freeplay, theta_0 = 0, type 1, stall on.
# phi_a = 1.5 deg read as the full dead space (half-width 0.75 deg, the reading that puts the
# paper's 1 deg / 2 deg threshold of Fig. 8 where the paper has it; docs/validation.md §4).
# Each airspeed starts from the static equilibrium plucked by phi_r(0) = 3.5 deg (above the
# unstable branch) and runs 10 s; the root-pitch maxima of the last 6 s are the section.
map: model II freeplay bifurcation (Fig. 13)
blade: model_II
overrides: {root.freeplay_half_width: 0.01308997}
setting_angle_deg: 0.0
aerodynamics: {stall: true, geometric_nonlinearity: true}
initial_root_pitch_deg: 3.5
axes:
  airspeed: {start: 6.0, stop: 16.0, step: 0.25}
duration: 10.0
settle: 4.0
channel: root_pitch
batch_size: 8
