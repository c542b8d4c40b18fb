name: exotic25
dataset_version: '1'
description: exotic sweep
seed: 825320
train_fraction: 0.6
disjoint_pools: true
sensor:
  model: vlp16
  rotation_hz: 5.0
  mount:
    height_m: 0.82
    roll_deg: -3.9
    pitch_deg: 1.1
    yaw_deg: 27.6
  noise:
    range_sigma_m: 0.001
    per_laser_bias_sigma_m: 0.016
    dropout: false
    base_dropout: 0.027
  beam:
    divergence_mrad: 1.5
    subrays: 3
    returns: dual
  min_range_m: 1.0
  max_range_m: 115.0
scene:
  trees:
  - 0
  - 3
  primitives:
  - 0
  - 2
  drones:
  - 0
  - 4
  ground: true
  drone_span_m:
  - 0.2
  - 2.0
  airframes:
  - quadcopter
  - hexacopter
  - octocopter
  - fixed_wing
  - vtol
  payload_fraction: 0.3
  landing_gear_fraction: 0.3
  drone_tilt_deg:
  - 0.0
  - 25.0
  dark_drone_fraction: 0.3
  confusers:
    birds:
    - 0
    - 4
    balloons:
    - 0
    - 2
    mounted:
    - 0
    - 2
    branches:
    - 0
    - 2
  tree_pool_size: 8
  drone_pool_size: 64
groups:
- name: scene
  scenario: static
  count: 60
- name: linear
  scenario: linear
  count: 1
  frames: 6
  split: test
  background: false
- name: maneuver
  scenario: maneuver
  count: 1
  frames: 5
  split: test
  background: true
- name: canopy-pass
  scenario: canopy_pass
  count: 1
  frames: 6
  split: test
  background: false
- name: crossing
  scenario: crossing
  count: 1
  frames: 5
  split: test
  background: true
  motion:
    drones:
    - 2
    - 3
- name: range-sweep
  scenario: range_sweep
  count: 1
  frames: 8
  split: test
  background: true
