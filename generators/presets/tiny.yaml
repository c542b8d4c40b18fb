# tiny: a few seconds; for tests. Four single-frame scenes and one short moving-drone sequence.
name: tiny
dataset_version: "1"
description: Smoke-test dataset, seconds to generate.
seed: 0
train_fraction: 0.5
sensor:
  model: hdl64e
  rotation_hz: 10.0
  mount: {height_m: 6.0}
scene:
  trees: [1, 2]
  primitives: [1, 2]
  drones: [1, 2]
  drone_altitude_m: [3.0, 7.0]
groups:
  - name: scene
    scenario: static
    count: 4
  - name: linear
    scenario: linear
    count: 1
    frames: 5
    split: test
    scene: {drones: [1, 1]}
    motion: {speed_mps: [10.0, 15.0], range_m: [12.0, 18.0], altitude_m: [5.5, 6.5]}
