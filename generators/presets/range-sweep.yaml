# range-sweep: a drone flies straight outwards, level with an upright HDL-64E, from 5 m until the
# sensor loses it (returns fade with range; none beyond 120 m). Measures detection versus range.
name: range-sweep
dataset_version: "1"
description: A drone flying outwards level with the sensor until it is lost.
seed: 54
train_fraction: 0.0
sensor:
  model: hdl64e
  rotation_hz: 10.0
  mount: {height_m: 1.8}
scene:
  drone_span_m: [0.3, 1.2]
groups:
  - name: sweep
    scenario: range_sweep
    count: 5
    frames: 130
    background: false
    motion: {speed_mps: [12.0, 12.0], range_m: [5.0, 5.0]}
