name: exotic23
dataset_version: '1'
description: exotic sweep
seed: 395335
train_fraction: 0.6
disjoint_pools: true
sensor:
  model: dome64
  rotation_hz: 10.0
  mount:
    height_m: 5.13
    roll_deg: 11.5
    pitch_deg: 16.8
    yaw_deg: 156.6
  noise:
    range_sigma_m: 0.016
    per_laser_bias_sigma_m: 0.018
    dropout: true
    base_dropout: 0.068
  beam:
    divergence_mrad: 3.0
    subrays: 4
    returns: dual
  min_range_m: 1.0
  max_range_m: 104.0
scene:
  trees:
  - 0
  - 3
  primitives:
  - 0
  - 0
  drones:
  - 0
  - 3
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
    - 6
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
  frames: 10
  split: test
  background: true
- name: maneuver
  scenario: maneuver
  count: 1
  frames: 4
  split: test
  background: false
- name: canopy-pass
  scenario: canopy_pass
  count: 1
  frames: 8
  split: test
  background: false
- name: crossing
  scenario: crossing
  count: 1
  frames: 11
  split: test
  background: true
  motion:
    drones:
    - 2
    - 3
- name: range-sweep
  scenario: range_sweep
  count: 1
  frames: 10
  split: test
  background: false
