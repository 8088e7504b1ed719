# Which freeplay did the rig have? Model updating from a recorded bag (issue 19): the bag of
# campaign 03 (docs/make_campaigns.py writes it to runs/docs-03_freeplay_initial_disturbance/bag;
# run that first), recorded by the ROS node suite with the dead band read as the full gap
# (half-width 0.75 deg = 0.01309 rad). Fitted from the default reading's 1.5 deg (0.02618 rad):
# the freeplay half-width, to the root-pitch LCO amplitude of its third point (10.5 m/s,
# phi_r(0) = 2 deg, bag time 38-47.5 s, the LCO settled). Held out: the LCO frequency and the
# tip-twist amplitude of the same window, and the second point's LCO (9.5 m/s, 26-31 s).
# The model run is a 2 deg pluck from rest at the point's airspeed, its first 6 s discarded;
# the rig's pluck came after the previous point's motion, so only the attractor is compared.
calibration: model II freeplay from the campaign 03 bag
blade: model_II
overrides: {root.freeplay_half_width: 0.02617994}
parameters:
  root.freeplay_half_width: {bounds: [0.005, 0.03]}
targets:
  - {quantity: lco_amplitude, bag: ../runs/docs-03_freeplay_initial_disturbance/bag,
     window_s: [38.0, 47.5], channel: root_pitch, sigma: 0.02, airspeed: 10.5,
     initial_root_pitch_deg: 2.0, stall: true, duration: 15.5, settle: 6.0, band_hz: [2, 40]}
held_out:
  - {quantity: psd_peak_frequency, bag: ../runs/docs-03_freeplay_initial_disturbance/bag,
     window_s: [38.0, 47.5], channel: root_pitch, sigma: 0.1, airspeed: 10.5,
     initial_root_pitch_deg: 2.0, stall: true, duration: 15.5, settle: 6.0, band_hz: [2, 40]}
  - {quantity: lco_amplitude, bag: ../runs/docs-03_freeplay_initial_disturbance/bag,
     window_s: [38.0, 47.5], channel: tip_twist, sigma: 0.02, airspeed: 10.5,
     initial_root_pitch_deg: 2.0, stall: true, duration: 15.5, settle: 6.0, band_hz: [2, 40]}
  - {quantity: lco_amplitude, bag: ../runs/docs-03_freeplay_initial_disturbance/bag,
     window_s: [26.0, 31.0], channel: root_pitch, sigma: 0.02, airspeed: 9.5,
     initial_root_pitch_deg: 2.0, stall: true, duration: 11.0, settle: 6.0, band_hz: [2, 40]}
starts: 2
