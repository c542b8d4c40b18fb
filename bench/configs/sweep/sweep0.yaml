name: sweep0
dataset_version: '1'
description: robustness sweep
seed: 512581
train_fraction: 0.7
sensor:
  model: hdl64e
  rotation_hz: 5.0
  mount:
    height_m: 4.02
    roll_deg: 2.7
    pitch_deg: -5.2
    yaw_deg: -52.9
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
  - 10.0
  - 11.0
  canopy_radius_m: &id001
  - 1.4
  - 5.4
  leaf_density_per_m3: &id002
  - 110.0
  - 178.0
  tree_pool_seed: 233
  drone_pool_seed: 817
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
      height_m: 1.08
      pitch_deg: 24.5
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
