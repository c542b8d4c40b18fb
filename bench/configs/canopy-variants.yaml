# The canopy pass (paper section 5.1) under canopies and mounts it was not tuned on: tall dense
# trees seen from a low mount at 14-20 m (variant a), small sparse trees close by (b), and mid-size
# trees from a 1 m mount tilted up 20 degrees (c). For `skyscan track`:
#   skyscan generate bench/configs/canopy-variants.yaml --out data/canopy-variants
#   skyscan track data/canopy-variants --methods rbnn-voxnet-kf rbnn-voxnet-corr --detector ... --json v.json
preset: canopy-pass
name: canopy-variants
description: The canopy pass under three canopies and mounts it was not tuned on.
seed: 4711
groups:
  - name: a
    scenario: canopy_pass
    count: 8
    frames: 50
    background: false
    sensor: {mount: {height_m: 1.5, pitch_deg: 12.0}}
    scene: {tree_height_m: [7.0, 9.0], canopy_radius_m: [3.0, 4.0], leaf_density_per_m3: [180.0, 250.0]}
    motion: {speed_mps: [4.0, 7.0], range_m: [14.0, 20.0], canopy_offset: [0.3, 0.7]}
  - name: b
    scenario: canopy_pass
    count: 8
    frames: 50
    background: false
    sensor: {mount: {height_m: 2.2, pitch_deg: 18.0}}
    scene: {tree_height_m: [4.0, 5.0], canopy_radius_m: [1.2, 1.8], leaf_density_per_m3: [60.0, 100.0]}
    motion: {speed_mps: [2.0, 3.5], range_m: [9.0, 12.0], canopy_offset: [0.3, 0.7]}
  - name: c
    scenario: canopy_pass
    count: 8
    frames: 50
    background: false
    sensor: {mount: {height_m: 1.0, pitch_deg: 20.0}}
    scene: {tree_height_m: [5.5, 8.0], canopy_radius_m: [2.5, 3.5], leaf_density_per_m3: [120.0, 200.0]}
    motion: {speed_mps: [3.0, 6.0], range_m: [10.0, 18.0], canopy_offset: [0.3, 0.7]}
