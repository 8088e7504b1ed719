# A small map for the tests (seconds): model II with freeplay, 3 airspeeds x 3 plucks.
map: small freeplay map
blade: model_II
overrides: {root.freeplay_half_width: 0.0131}
setting_angle_deg: 0.0
axes:
  airspeed: [9.5, 10.5, 11.5]
  initial_root_pitch_deg: [1.0, 2.0, 3.0]
duration: 2.0
settle: 1.0
channel: root_pitch
batch_size: 2
