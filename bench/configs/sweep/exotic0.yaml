name: exotic0
dataset_version: '1'
description: exotic sweep
seed: 911013
train_fraction: 0.6
disjoint_pools: false
sensor:
  model: hdl64e
  rotation_hz: 10.0
  mount:
    height_m: 1.11
    roll_deg: -3.0
    pitch_deg: -13.0
    yaw_deg: 170.1
  noise:
    range_sigma_m: 0.02
    per_laser_bias_sigma_m: 0.005
    dropout: true
    base_dropout: 0.096
  beam:
    divergence_mrad: 0.0
    subrays: 4
    returns: dual
scene:
  trees:
  - 0
  - 3
  primitives:
  - 0
  - 0
  drones:
  - 0
  - 5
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
  tree_pool_size: 8
  drone_pool_size: 64
groups:
- name: scene
  scenario: static
  count: 60
- name: linear
  scenario: linear
  count: 1
  frames: 12
  split: test
  background: true
- name: maneuver
  scenario: maneuver
  count: 1
  frames: 7
  split: test
  background: false
- name: canopy-pass
  scenario: canopy_pass
  count: 1
  frames: 12
  split: test
  background: true
- name: crossing
  scenario: crossing
  count: 1
  frames: 3
  split: test
  background: false
  motion:
    drones:
    - 2
    - 3
- name: range-sweep
  scenario: range_sweep
  count: 1
  frames: 2
  split: test
  background: true
