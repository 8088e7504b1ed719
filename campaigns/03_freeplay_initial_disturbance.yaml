# Campaign 3: freeplay at the root, the effect of the initial disturbance (paper Figs. 8-12).
campaign: Freeplay - initial disturbance decides the motion
description: >
  Model II with freeplay phi_a = 1.5 deg read as the full gap (half-width 0.75 deg: the reading
  that reproduces the paper's pluck threshold, see docs/validation.md section 4), theta_0 = 0.
  At U = 10.5 m/s a 1 deg pluck settles to a rest position by the band edge while a 2 deg pluck
  grows into the freeplay limit cycle (Fig. 8); at 9.5 m/s the motion about the rest position
  phi_p+ is irregular (the paper: aperiodic or chaotic, Fig. 12). The 9.5 m/s point sits between
  the two 10.5 m/s ones. Each pluck comes 1.5 s into its point, after the tunnel ramp, and
  replaces the blade's twist state whatever the previous point left (the paper's plucks start
  from rest; the motion is sensitive to it, as the paper says).
blade: model_II
setting_angle_deg: 0.0
root: {freeplay_half_width_deg: 0.75}
aerodynamics: {stall: true, geometric_nonlinearity: true}
sample_rate: 1000
mode: fast
rate_factor: 5.0
tunnel: {ramp_rate: 10.0}
safety: {twist_limit_deg: 40.0, on_abort: continue}
analysis: {reference_channel: root_pitch, lco_window: 10.0}
points:
  - {airspeed: 10.5, dwell: 12.0, label: "phi_r(0) = 1 deg",
     excitation: {type: pluck, amplitude_deg: 1.0, start: 1.5}}
  - {airspeed: 9.5, dwell: 20.0, label: "phi_r(0) = 2 deg",
     excitation: {type: pluck, amplitude_deg: 2.0, start: 1.5}}
  - {airspeed: 10.5, dwell: 16.0, label: "phi_r(0) = 2 deg",
     excitation: {type: pluck, amplitude_deg: 2.0, start: 1.5}}
paper:
  motions:
    quantity: motion per point (10.5 m/s 1 deg, 9.5 m/s 2 deg, 10.5 m/s 2 deg)
    ours: motions
    theory: static equilibrium; aperiodic/chaotic about phi_p+ = 1.6 deg; limit cycle
    test: static equilibrium; chaotic; limit cycle
