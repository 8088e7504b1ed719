# Tang & Dowell (1993), Table 1, model II: the dynamic-test blade with a root pitch spring.
# SI units, angles in radians. Conversions and derived stiffnesses: physics.md §2 (1 lbf = 4.448222 N,
# 1 in = 0.0254 m; Table 1's "lb^2/in^2" for m is read as lb s^2/in^2).
# Chordwise offsets are positive toward the leading edge (ahead of the elastic axis).
name: Tang-Dowell model II
source: Tang & Dowell, AIAA J. 31(6), 1993, Table 1 (model II)
blade:
  span: 0.499872                   # m      R = 19.68 in
  chord: 0.08001                   # m      c = 3.15 in (c/R = 0.16)
  mass_per_length: 0.324054        # kg/m   0.47e-4 lb s^2/in^2
  flap_bending_stiffness: 6.46116  # N m^2  EI_1 from omega_z = 10 Hz (clamped-free, beta1 R = 1.8751)
  lag_bending_stiffness: 35.6817   # N m^2  EI_2 from omega_y = 23.5 Hz
  torsional_stiffness: 7.17454     # N m^2  GJ = 0.25e4 lb in^2
  mass_radius_of_gyration: 0.0291846  # m   K_m = 1.149 in, about the elastic axis
  mass_centroid_offset: -0.008001  # m      ybar_am = -0.1: mass centroid 0.1 c aft of the EA
  aerodynamic_centre_offset: 0.0040005  # m ybar_ac = -0.05 in dM_x = dM_0 - y_ac dF_w: a.c. 0.05 c ahead (EA at 0.30 c)
  structural_damping_ratio: 0.0    # -      not given in the paper (physics.md U11)
root:
  condition: spring
  pitch_stiffness: 2.10378         # N m/rad  K_phi_s = 18.62 lb in/rad
  freeplay_half_width: 0.0         # rad      set 0.0261799 (1.5 deg) for the freeplay cases (Figs. 8-14);
                                   #          other readings of the paper's 1.5 deg: docs/validation.md §4
  freeplay_centre: 0.0             # rad
  preload_moment: 0.0              # N m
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
  modes: 2                         # N: the paper's dynamic runs
  strips: 4                        # NN: the paper's four equal strips (Delta_l = 0.25)
  strip_rule: midpoint
  torsion_basis: linear_modes
instruments:
  bending_gauge_stations: [0.04, 0.29]
  torsion_gauge_stations: [0.08, 0.33]
  # Spar section inferred from EI_1, EI_2, GJ as a solid aluminium rectangle (E = 70 GPa):
  # about 10.9 mm x 4.66 mm, which also reproduces GJ (7.0 vs 7.17 N m^2).
  flap_gauge_fibre_distance: 2.33e-3   # m  half spar thickness
  lag_gauge_fibre_distance: 5.45e-3    # m  half spar width
  torsion_gauge_shear_arm: 4.66e-3     # m  gamma = phi' x arm at the mid long side
