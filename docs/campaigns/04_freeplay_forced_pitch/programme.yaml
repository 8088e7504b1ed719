points:
- airspeed: 9.0
  dwell: 16.0
  excitation:
    type: sine
    amplitude: 0.017453292519943295
    frequency: 4.3
    start: 0.5
    ramp: 0.5
