name: sweep1
dataset_version: '1'
description: robustness sweep
seed: 420399
train_fraction: 0.7
sensor:
  model: vlp16
  rotation_hz: 20.0
  mount:
    height_m: 4.11
    roll_deg: -7.1
    pitch_deg: 13.3
    yaw_deg: 130.6
scene:
  trees:
  - 0
  - 2
  primitives:
  - 0
  - 3
  drones:
  - 1
  - 4
  tree_height_m:
  - 4.4
  - 16.5
  canopy_radius_m: &id001
  - 2.7
  - 4.5
  leaf_density_per_m3: &id002
  - 112.0
  - 173.0
  tree_pool_seed: 622
  drone_pool_seed: 900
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
      height_m: 2.47
      pitch_deg: 19.2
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
