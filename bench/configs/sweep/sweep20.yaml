name: sweep20
dataset_version: '1'
description: robustness sweep
seed: 429388
train_fraction: 0.7
sensor:
  model: hdl64e
  rotation_hz: 5.0
  mount:
    height_m: 1.1
    roll_deg: -0.6
    pitch_deg: 3.4
    yaw_deg: -115.3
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
  - 12.0
  - 14.7
  canopy_radius_m: &id001
  - 2.5
  - 3.2
  leaf_density_per_m3: &id002
  - 91.0
  - 98.0
  tree_pool_seed: 130
  drone_pool_seed: 46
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
      height_m: 1.99
      pitch_deg: 13.4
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
