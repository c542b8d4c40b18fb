name: exotic5
dataset_version: '1'
description: exotic sweep
seed: 794159
train_fraction: 0.6
disjoint_pools: true
sensor:
  model: vlp16
  rotation_hz: 5.0
  mount:
    height_m: 2.96
    roll_deg: -4.8
    pitch_deg: -6.7
    yaw_deg: -115.5
  noise:
    range_sigma_m: 0.036
    per_laser_bias_sigma_m: 0.001
    dropout: true
    base_dropout: 0.081
  beam:
    divergence_mrad: 0.0
    subrays: 3
    returns: strongest
scene:
  trees:
  - 0
  - 6
  primitives:
  - 0
  - 0
  drones:
  - 0
  - 2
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
    - 1
    balloons:
    - 0
    - 2
    mounted:
    - 0
    - 2
    branches:
    - 0
    - 2
  tree_pool_size: 32
  drone_pool_size: 4
groups:
- name: scene
  scenario: static
  count: 60
- name: linear
  scenario: linear
  count: 1
  frames: 5
  split: test
  background: false
- name: maneuver
  scenario: maneuver
  count: 1
  frames: 9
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
  frames: 4
  split: test
  background: false
