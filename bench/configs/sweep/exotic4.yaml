name: exotic4
dataset_version: '1'
description: exotic sweep
seed: 319716
train_fraction: 0.6
disjoint_pools: true
sensor:
  model: hdl64e
  rotation_hz: 15.0
  mount:
    height_m: 3.71
    roll_deg: -0.3
    pitch_deg: -12.2
    yaw_deg: 54.1
  noise:
    range_sigma_m: 0.009
    per_laser_bias_sigma_m: 0.002
    dropout: true
    base_dropout: 0.031
  beam:
    divergence_mrad: 1.5
    subrays: 4
    returns: dual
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
  tree_pool_size: 8
  drone_pool_size: 4
groups:
- name: scene
  scenario: static
  count: 60
- name: linear
  scenario: linear
  count: 1
  frames: 7
  split: test
  background: true
- name: maneuver
  scenario: maneuver
  count: 1
  frames: 4
  split: test
  background: true
- name: canopy-pass
  scenario: canopy_pass
  count: 1
  frames: 9
  split: test
  background: false
- name: crossing
  scenario: crossing
  count: 1
  frames: 2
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
  background: false
