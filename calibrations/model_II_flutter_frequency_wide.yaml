# The same question as model_II_flutter_frequency.yaml with five inputs: can any of Table 1's
# uncertain section properties give U_cr = 25.7 m/s at f_cr = 15.8 Hz? Bounds: the offsets as
# there, GJ and the radius of gyration ±20 % (the paper: stiffnesses from a static test,
# frequencies 3-5 % off), the lift-curve slope 5.0 … 2π.
calibration: model II flutter speed and frequency, five inputs
blade: model_II
parameters:
  blade.aerodynamic_centre_offset: {bounds: [-0.008, 0.008]}
  blade.mass_centroid_offset: {bounds: [-0.016, 0.0]}
  blade.torsional_stiffness: {bounds: [5.74, 8.61]}
  blade.mass_radius_of_gyration: {bounds: [0.02335, 0.03502]}
  airfoil.lift_curve_slope: {bounds: [5.0, 6.2832]}
targets:
  - {quantity: flutter_speed, value: 25.7, sigma: 0.3, source: "paper, theory N = 2"}
  - {quantity: flutter_frequency, value: 15.8, sigma: 0.3, source: "paper, theory N = 2"}
held_out:
  - {quantity: flutter_speed, value: 26.1, sigma: 0.3, source: "paper, theory N = 3",
     overrides: {discretisation.modes: 3}}
  - {quantity: mode_frequency, mode: torsion 1, airspeed: 15.6, value: 17.75, sigma: 0.55,
     source: "paper, first twist 17.2-18.3 Hz (forced response, 15.6 m/s)"}
speeds: {start: 10.0, stop: 50.0, step: 1.0}
starts: 4
