# Model II with an early, gradual static stall, as at the rig's low Reynolds number
# (Re = 5-15e4): alpha_st = 10.21 deg and stall width 5 deg in the parametric NACA 0012 fit
# (C_l,max 1.05 at 10.75 deg, against 1.32 at 13.25 deg in model_II.yaml). Everything else is
# model_II.yaml. The two polar inputs are the fit of calibrations/model_II_theta10_stall.yaml
# (docs/calibrations/model_II_theta10_stall/report.md) to the paper's theta_0 = 10 deg type 1
# LCO onset and divergence (Fig. 3), rounded; docs/stall_study.md has the other inputs tried.
# The paper states alpha_st = 13 deg (from its static data, Ref. 14), so model_II keeps 13 deg;
# this file is the alternative its theta_0 = 10 deg dynamics point to.
name: Tang-Dowell model II, low-Re stall variant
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
  freeplay_half_width: 0.0         # rad      set 0.0261799 (1.5 deg) for the freeplay cases (Figs. 8-14)
  freeplay_centre: 0.0             # rad
  preload_moment: 0.0              # N m
environment:
  air_density: 1.18                # kg/m^3  Durham NC, ~120 m, ~22 C (physics.md §2.4; not in the paper)
  gravity: true                    # blade mounted vertically, root at the bottom
  gravitational_acceleration: 9.80665
airfoil:
  name: NACA 0012
  lift_curve_slope: 5.73           # 1/rad
  stall_angle: 0.1781981166        # rad (10.21 deg; the paper states 13 deg)
  zero_lift_drag: 0.012
  attached_drag_quadratic: 0.5     # 1/rad^2
  zero_lift_moment: 0.0
  static_polar: naca0012_low_re_stall_fit.csv  # python -m blade_sim.polar_fit --stall-angle 10.21 --stall-width 5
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
