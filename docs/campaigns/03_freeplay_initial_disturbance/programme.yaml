points:
- airspeed: 10.5
  dwell: 12.0
  excitation:
    type: pluck
    amplitude: 0.017453292519943295
    start: 1.5
- airspeed: 9.5
  dwell: 20.0
  excitation:
    type: pluck
    amplitude: 0.03490658503988659
    start: 1.5
- airspeed: 10.5
  dwell: 16.0
  excitation:
    type: pluck
    amplitude: 0.03490658503988659
    start: 1.5
