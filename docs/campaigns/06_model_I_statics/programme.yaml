points:
- airspeed: 18.03
  dwell: 3.0
  excitation:
    type: none
    amplitude: 0.0
- airspeed: 18.03
  dwell: 3.0
  excitation:
    type: none
    amplitude: 0.0
- airspeed: 18.03
  dwell: 3.0
  excitation:
    type: none
    amplitude: 0.0
- airspeed: 18.03
  dwell: 3.0
  excitation:
    type: none
    amplitude: 0.0
- airspeed: 18.03
  dwell: 3.0
  excitation:
    type: none
    amplitude: 0.0
- airspeed: 25.5
  dwell: 3.0
  excitation:
    type: none
    amplitude: 0.0
- airspeed: 25.5
  dwell: 3.0
  excitation:
    type: none
    amplitude: 0.0
- airspeed: 25.5
  dwell: 3.0
  excitation:
    type: none
    amplitude: 0.0
- airspeed: 25.5
  dwell: 3.0
  excitation:
    type: none
    amplitude: 0.0
- airspeed: 25.5
  dwell: 3.0
  excitation:
    type: none
    amplitude: 0.0
