points:
- airspeed: 18.0
  dwell: 8.0
  excitation:
    type: pluck
    amplitude: 0.017453292519943295
    start: 0.5
- airspeed: 19.0
  dwell: 8.0
  excitation:
    type: pluck
    amplitude: 0.017453292519943295
    start: 0.5
- airspeed: 20.0
  dwell: 8.0
  excitation:
    type: pluck
    amplitude: 0.017453292519943295
    start: 0.5
- airspeed: 21.0
  dwell: 8.0
  excitation:
    type: pluck
    amplitude: 0.017453292519943295
    start: 0.5
- airspeed: 22.0
  dwell: 8.0
  excitation:
    type: pluck
    amplitude: 0.017453292519943295
    start: 0.5
- airspeed: 22.5
  dwell: 8.0
  excitation:
    type: pluck
    amplitude: 0.017453292519943295
    start: 0.5
- airspeed: 23.0
  dwell: 8.0
  excitation:
    type: pluck
    amplitude: 0.017453292519943295
    start: 0.5
- airspeed: 23.5
  dwell: 8.0
  excitation:
    type: pluck
    amplitude: 0.017453292519943295
    start: 0.5
- airspeed: 24.0
  dwell: 8.0
  excitation:
    type: pluck
    amplitude: 0.017453292519943295
    start: 0.5
