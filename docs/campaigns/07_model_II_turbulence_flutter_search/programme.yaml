points:
- airspeed: 15.0
  dwell: 120.0
  excitation:
    type: none
    amplitude: 0.0
- airspeed: 17.0
  dwell: 120.0
  excitation:
    type: none
    amplitude: 0.0
- airspeed: 19.0
  dwell: 120.0
  excitation:
    type: none
    amplitude: 0.0
- airspeed: 21.0
  dwell: 120.0
  excitation:
    type: none
    amplitude: 0.0
- airspeed: 23.0
  dwell: 120.0
  excitation:
    type: none
    amplitude: 0.0
- airspeed: 24.0
  dwell: 120.0
  excitation:
    type: none
    amplitude: 0.0
- airspeed: 25.0
  dwell: 120.0
  excitation:
    type: none
    amplitude: 0.0
