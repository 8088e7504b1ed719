points:
- airspeed: 18.03
  dwell: 3.0
  excitation:
    type: none
    amplitude: 0.0
  setting_angle: 0.0
- airspeed: 18.03
  dwell: 3.0
  excitation:
    type: none
    amplitude: 0.0
  setting_angle: 0.05235987755982989
- airspeed: 18.03
  dwell: 3.0
  excitation:
    type: none
    amplitude: 0.0
  setting_angle: 0.10471975511965978
- airspeed: 18.03
  dwell: 3.0
  excitation:
    type: none
    amplitude: 0.0
  setting_angle: 0.15707963267948966
- airspeed: 18.03
  dwell: 3.0
  excitation:
    type: none
    amplitude: 0.0
  setting_angle: 0.20943951023931956
- airspeed: 25.5
  dwell: 3.0
  excitation:
    type: none
    amplitude: 0.0
  setting_angle: 0.0
- airspeed: 25.5
  dwell: 3.0
  excitation:
    type: none
    amplitude: 0.0
  setting_angle: 0.05235987755982989
- airspeed: 25.5
  dwell: 3.0
  excitation:
    type: none
    amplitude: 0.0
  setting_angle: 0.10471975511965978
- airspeed: 25.5
  dwell: 3.0
  excitation:
    type: none
    amplitude: 0.0
  setting_angle: 0.15707963267948966
- airspeed: 25.5
  dwell: 3.0
  excitation:
    type: none
    amplitude: 0.0
  setting_angle: 0.20943951023931956
