# canopy-pass: the paper's tracking scene (its section 5.1). A drone flies a straight line through
# the edge of a tree canopy, so that leaves hide it partly or wholly for some frames. The HDL-64E is
# tilted up 15 degrees so that a drone at canopy height, 12-16 m away, is in its view.
name: canopy-pass
dataset_version: "1"
description: A drone on a straight path through the edge of a tree canopy (paper section 5.1).
seed: 51
train_fraction: 0.0
sensor:
  model: hdl64e
  rotation_hz: 10.0
  mount: {height_m: 1.8, pitch_deg: 15.0}
scene:
  tree_height_m: [5.0, 6.5]
  canopy_radius_m: [2.0, 3.0]
  leaf_density_per_m3: [120.0, 160.0]
  drone_span_m: [0.5, 1.0]
groups:
  - name: canopy
    scenario: canopy_pass
    count: 10
    frames: 50
    background: false
    motion: {speed_mps: [3.0, 5.0], range_m: [12.0, 16.0], canopy_offset: [0.3, 0.7]}
