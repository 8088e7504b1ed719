points:
- airspeed: 10.0
  dwell: 3.0
  excitation:
    type: pluck
    amplitude: 0.017453292519943295
    start: 0.5
- airspeed: 12.0
  dwell: 3.0
  excitation:
    type: pluck
    amplitude: 0.017453292519943295
    start: 0.5
- airspeed: 14.0
  dwell: 3.0
  excitation:
    type: pluck
    amplitude: 0.017453292519943295
    start: 0.5
- airspeed: 16.0
  dwell: 3.0
  excitation:
    type: pluck
    amplitude: 0.017453292519943295
    start: 0.5
- airspeed: 18.0
  dwell: 3.0
  excitation:
    type: pluck
    amplitude: 0.017453292519943295
    start: 0.5
- airspeed: 20.0
  dwell: 3.0
  excitation:
    type: pluck
    amplitude: 0.017453292519943295
    start: 0.5
- airspeed: 22.0
  dwell: 3.0
  excitation:
    type: pluck
    amplitude: 0.017453292519943295
    start: 0.5
- airspeed: 23.0
  dwell: 3.0
  excitation:
    type: pluck
    amplitude: 0.017453292519943295
    start: 0.5
- airspeed: 24.0
  dwell: 3.0
  excitation:
    type: pluck
    amplitude: 0.017453292519943295
    start: 0.5
- airspeed: 25.0
  dwell: 3.0
  excitation:
    type: pluck
    amplitude: 0.017453292519943295
    start: 0.5
- airspeed: 26.0
  dwell: 6.0
  excitation:
    type: pluck
    amplitude: 0.017453292519943295
    start: 0.5
- airspeed: 27.0
  dwell: 6.0
  excitation:
    type: pluck
    amplitude: 0.017453292519943295
    start: 0.5
