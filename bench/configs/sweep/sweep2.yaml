name: sweep2
dataset_version: '1'
description: robustness sweep
seed: 236437
train_fraction: 0.7
sensor:
  model: os128
  rotation_hz: 5.0
  mount:
    height_m: 2.89
    roll_deg: -1.3
    pitch_deg: -1.8
    yaw_deg: -133.1
scene:
  trees:
  - 0
  - 4
  primitives:
  - 0
  - 3
  drones:
  - 1
  - 4
  tree_height_m:
  - 10.3
  - 12.4
  canopy_radius_m: &id001
  - 3.7
  - 4.1
  leaf_density_per_m3: &id002
  - 41.0
  - 126.0
  tree_pool_seed: 28
  drone_pool_seed: 578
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
      height_m: 1.26
      pitch_deg: 16.7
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
