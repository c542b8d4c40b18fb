name: exotic21
dataset_version: '1'
description: exotic sweep
seed: 290333
train_fraction: 0.6
disjoint_pools: false
sensor:
  model: vlp16
  rotation_hz: 15.0
  mount:
    height_m: 0.52
    roll_deg: 1.6
    pitch_deg: -1.8
    yaw_deg: 108.1
  noise:
    range_sigma_m: 0.029
    per_laser_bias_sigma_m: 0.018
    dropout: true
    base_dropout: 0.094
  beam:
    divergence_mrad: 3.0
    subrays: 7
    returns: dual
  min_range_m: 1.0
  max_range_m: 44.0
scene:
  trees:
  - 0
  - 5
  primitives:
  - 0
  - 2
  drones:
  - 0
  - 5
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
    - 0
    balloons:
    - 0
    - 2
    mounted:
    - 0
    - 2
    branches:
    - 0
    - 2
  tree_pool_size: 64
  drone_pool_size: 16
groups:
- name: scene
  scenario: static
  count: 60
- name: linear
  scenario: linear
  count: 1
  frames: 2
  split: test
  background: false
- name: maneuver
  scenario: maneuver
  count: 1
  frames: 4
  split: test
  background: false
- name: canopy-pass
  scenario: canopy_pass
  count: 1
  frames: 5
  split: test
  background: false
- name: crossing
  scenario: crossing
  count: 1
  frames: 12
  split: test
  background: true
  motion:
    drones:
    - 2
    - 3
- name: range-sweep
  scenario: range_sweep
  count: 1
  frames: 7
  split: test
  background: true
