name: exotic6
dataset_version: '1'
description: exotic sweep
seed: 617883
train_fraction: 0.6
disjoint_pools: true
sensor:
  model: os128
  rotation_hz: 5.0
  mount:
    height_m: 4.58
    roll_deg: 13.1
    pitch_deg: -6.9
    yaw_deg: -55.5
  noise:
    range_sigma_m: 0.027
    per_laser_bias_sigma_m: 0.012
    dropout: true
    base_dropout: 0.032
  beam:
    divergence_mrad: 0.0
    subrays: 7
    returns: strongest
scene:
  trees:
  - 0
  - 2
  primitives:
  - 0
  - 3
  drones:
  - 0
  - 1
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
    - 2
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
  frames: 5
  split: test
  background: true
- name: canopy-pass
  scenario: canopy_pass
  count: 1
  frames: 3
  split: test
  background: true
- name: crossing
  scenario: crossing
  count: 1
  frames: 9
  split: test
  background: false
  motion:
    drones:
    - 2
    - 3
- name: range-sweep
  scenario: range_sweep
  count: 1
  frames: 3
  split: test
  background: true
