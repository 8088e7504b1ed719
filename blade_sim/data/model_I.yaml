# Tang & Dowell (1993), Table 1, model I: the static-test blade, clamped at the root.
# SI units, angles in radians. Conversions and derived stiffnesses: physics.md §2 (1 lbf = 4.448222 N,
# 1 in = 0.0254 m; Table 1's "lb^2/in^2" for m is read as lb s^2/in^2).
# Chordwise offsets are positive toward the leading edge (ahead of the elastic axis).
name: Tang-Dowell model I
source: Tang & Dowell, AIAA J. 31(6), 1993, Table 1 (model I)
blade:
  span: 0.499872                   # m      R = 19.68 in
  chord: 0.08001                   # m      c = 3.15 in (c/R = 0.16)
  mass_per_length: 0.399896        # kg/m   0.58e-4 lb s^2/in^2
  flap_bending_stiffness: 4.27231  # N m^2  EI_1 from omega_z = 7.32 Hz (clamped-free, beta1 R = 1.8751)
  lag_bending_stiffness: 121.275   # N m^2  EI_2 from omega_y = 39 Hz
  torsional_stiffness: 7.17454     # N m^2  GJ = 0.25e4 lb in^2
  mass_radius_of_gyration: 0.02572    # m   K_m = 1.0126 in, about the elastic axis
  mass_centroid_offset: -0.0040005 # m      ybar_am = -0.05: mass centroid 0.05 c aft of the EA
  aerodynamic_centre_offset: 0.0040005  # m ybar_ac = -0.05 in dM_x = dM_0 - y_ac dF_w: a.c. 0.05 c ahead (EA at 0.30 c)
  structural_damping_ratio: 0.0    # -      not given in the paper (physics.md U11)
root:
  condition: clamped               # model I is fully clamped at the root
environment:
  air_density: 1.18                # kg/m^3  Durham NC, ~120 m, ~22 C (physics.md §2.4; not in the paper)
  gravity: true                    # blade mounted vertically, root at the bottom
  gravitational_acceleration: 9.80665
airfoil:
  name: NACA 0012
  lift_curve_slope: 5.73           # 1/rad
  stall_angle: 0.2268928028        # rad (13 deg, the paper's alpha_st)
  zero_lift_drag: 0.012
  attached_drag_quadratic: 0.5     # 1/rad^2
  zero_lift_moment: 0.0
  static_polar: naca0012_tang_dowell_fit.csv
onera:
  reference_axis: elastic_axis
  lambda_lift: 0.17
  alpha_lift: 0.53
  drag_rate: 0.0
  stall_r: [0.2, 0.1]
  stall_a: [0.25, 0.1]
  stall_e: [0.0, -0.6]
  stall_e_form: petot
  inflow_angle: small_angle
discretisation:
  modes: 3                         # N: the paper uses three modes for the statics
  strips: 4                        # NN: the paper's four equal strips (Delta_l = 0.25)
  strip_rule: midpoint
  torsion_basis: linear_modes
instruments:
  bending_gauge_stations: [0.04, 0.29]
  torsion_gauge_stations: [0.08, 0.33]
  # Spar section inferred from EI_1, EI_2 as a solid aluminium rectangle (E = 70 GPa): about 18.2 mm x 3.42 mm.
  flap_gauge_fibre_distance: 1.71e-3   # m  half spar thickness
  lag_gauge_fibre_distance: 9.10e-3    # m  half spar width
  torsion_gauge_shear_arm: 3.42e-3     # m  gamma = phi' x arm at the mid long side
