name: exotic3
dataset_version: '1'
description: exotic sweep
seed: 368109
train_fraction: 0.6
disjoint_pools: false
sensor:
  model: dome64
  rotation_hz: 10.0
  mount:
    height_m: 2.07
    roll_deg: -3.7
    pitch_deg: 18.2
    yaw_deg: 138.2
  noise:
    range_sigma_m: 0.026
    per_laser_bias_sigma_m: 0.018
    dropout: true
    base_dropout: 0.024
  beam:
    divergence_mrad: 0.0
    subrays: 7
    returns: dual
scene:
  trees:
  - 0
  - 2
  primitives:
  - 0
  - 3
  drones:
  - 0
  - 4
  ground: false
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
  tree_pool_size: 64
  drone_pool_size: 4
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
  frames: 9
  split: test
  background: true
- name: canopy-pass
  scenario: canopy_pass
  count: 1
  frames: 8
  split: test
  background: true
- name: crossing
  scenario: crossing
  count: 1
  frames: 5
  split: test
  background: false
  motion:
    drones:
    - 2
    - 3
- name: range-sweep
  scenario: range_sweep
  count: 1
  frames: 10
  split: test
  background: true
