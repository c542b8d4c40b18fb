name: sweep3
dataset_version: '1'
description: robustness sweep
seed: 309431
train_fraction: 0.7
sensor:
  model: dome64
  rotation_hz: 10.0
  mount:
    height_m: 2.79
    roll_deg: -2.2
    pitch_deg: 12.2
    yaw_deg: -19.2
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
  - 3.4
  - 9.8
  canopy_radius_m: &id001
  - 2.4
  - 3.0
  leaf_density_per_m3: &id002
  - 49.0
  - 129.0
  tree_pool_seed: 595
  drone_pool_seed: 923
groups:
- name: scene
  scenario: static
  count: 120
- name: canopy
  scenario: canopy_pass
  count: 2
  frames: 25
  split: test
  background: false
  sensor:
    mount:
      height_m: 2.34
      pitch_deg: 18.9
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
