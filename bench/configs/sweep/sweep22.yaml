name: sweep22
dataset_version: '1'
description: robustness sweep
seed: 287457
train_fraction: 0.7
sensor:
  model: os128
  rotation_hz: 10.0
  mount:
    height_m: 1.18
    roll_deg: 6.9
    pitch_deg: 2.1
    yaw_deg: 113.6
scene:
  trees:
  - 0
  - 3
  primitives:
  - 0
  - 3
  drones:
  - 1
  - 4
  tree_height_m:
  - 11.2
  - 12.9
  canopy_radius_m: &id001
  - 4.2
  - 4.8
  leaf_density_per_m3: &id002
  - 42.0
  - 82.0
  tree_pool_seed: 858
  drone_pool_seed: 738
groups:
- name: scene
  scenario: static
  count: 120
- name: canopy
  scenario: canopy_pass
  count: 2
  frames: 25
  split: test
  background: true
  sensor:
    mount:
      height_m: 1.25
      pitch_deg: 12.9
  scene:
    tree_height_m:
    - 4.5
    - 7.0
    canopy_radius_m: *id001
    leaf_density_per_m3: *id002
  motion:
    speed_mps:
    - 2.0
    - 7.0
    range_m:
    - 8.0
    - 20.0
- name: linear
  scenario: linear
  count: 1
  frames: 15
  split: test
  motion:
    speed_mps:
    - 3.0
    - 14.0
    range_m:
    - 6.0
    - 25.0
