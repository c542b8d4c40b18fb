# quick: the demo. A few hundred paper-like single-frame scenes and a few short sequences
# (canopy passes, near-constant-velocity flights, a crossing), generated in well under a minute.
name: quick
dataset_version: "3"  # 2: bounded (Ornstein-Uhlenbeck) flights, clear of each other; 3: the flights
                      # and the crossing observable (as maneuver and crossing v2), all on an OS-128
description: Demo dataset - 300 paper-like scenes and five short sequences.
seed: 1
train_fraction: 0.8
sensor:
  model: hdl64e
  rotation_hz: 10.0
  mount: {height_m: 3.0}
scene:
  trees: [1, 3]
  primitives: [1, 2]
  drones: [1, 4]
groups:
  - name: scene
    scenario: static
    count: 300
  - name: canopy
    scenario: canopy_pass
    count: 2
    frames: 40
    split: test
    background: false
    sensor: {mount: {height_m: 1.8, pitch_deg: 15.0}}
    scene: {tree_height_m: [5.0, 6.5], canopy_radius_m: [2.0, 3.0], leaf_density_per_m3: [120.0, 160.0]}
    motion: {speed_mps: [3.0, 5.0], range_m: [12.0, 15.0], canopy_offset: [0.3, 0.7]}
  - name: linear
    scenario: linear
    count: 2
    frames: 20
    split: test
    sensor: {model: os128, mount: {height_m: 1.8}}
    scene: {drones: [1, 2], drone_altitude_m: [1.5, 4.0], drone_span_m: [0.5, 1.2], sensor_clearance_m: 6.0}
    motion: {speed_mps: [3.0, 8.0], range_m: [8.0, 16.0]}
  - name: crossing
    scenario: crossing
    count: 1
    frames: 20
    split: test
    sensor: {model: os128, mount: {height_m: 1.8}}
    scene: {drone_altitude_m: [2.0, 3.0], drone_span_m: [0.5, 1.2], sensor_clearance_m: 6.0}
    motion: {speed_mps: [2.0, 5.0], range_m: [10.0, 15.0], drones: [2, 3], crossing_altitude_gap_m: 1.0}
