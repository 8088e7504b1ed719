points:
- airspeed: 10.6
  dwell: 10.0
  excitation:
    type: sine
    amplitude: 0.008726646259971648
    frequency: 14.5
    start: 0.5
    ramp: 0.5
