# Can model II give the paper's theory U_cr = 25.7 m/s *and* f_cr = 15.8 Hz? (issue 19)
# The shipped blade gives 25.69 m/s at 13.96 Hz. Fitted: the chordwise offsets of the a.c. and
# of the mass centroid from the elastic axis and the root spring, the inputs Table 1 gives least
# reliably (physics.md §2, §10), within bounds a blade of this section could have.
# Held out: the paper's three-mode theory (26.1 m/s) and the first twist frequency the paper
# reads off the forced response at 15.6 m/s (17.2-18.3 Hz).
calibration: model II flutter speed and frequency
blade: model_II
parameters:
  blade.aerodynamic_centre_offset: {bounds: [-0.008, 0.008]}   # m: 0.1 c either side of the EA
  blade.mass_centroid_offset: {bounds: [-0.016, 0.0]}          # m: up to 0.2 c aft
  root.pitch_stiffness: {bounds: [1.0, 4.0]}                   # N m/rad (Table 1: 2.10)
targets:
  - {quantity: flutter_speed, value: 25.7, sigma: 0.3, source: "paper, theory N = 2"}
  - {quantity: flutter_frequency, value: 15.8, sigma: 0.3, source: "paper, theory N = 2"}
held_out:
  - {quantity: flutter_speed, value: 26.1, sigma: 0.3, source: "paper, theory N = 3",
     overrides: {discretisation.modes: 3}}
  - {quantity: mode_frequency, mode: torsion 1, airspeed: 15.6, value: 17.75, sigma: 0.55,
     source: "paper, first twist 17.2-18.3 Hz (forced response, 15.6 m/s)"}
speeds: {start: 10.0, stop: 50.0, step: 1.0}
starts: 6
