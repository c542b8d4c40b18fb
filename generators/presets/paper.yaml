# paper: the reproduction of the paper's data (its section 2): 1000 single-frame scenes of a few
# trees, primitives and drones placed uniformly over a 50 x 50 m field, drones up to 12.5 m high,
# no ground, scanned by an upright Velodyne HDL-64E at 10 Hz, split 4:1 into train and test.
#
# What the paper leaves unstated is calibrated (see the README): the sensor stands 3 m above the
# ground the objects stand on, and each scene has 1-3 trees, 1-2 primitives and 1-4 drones. With
# these, 1000 scenes give about the paper's 3700 scanned objects (>= 5 points), about 400 of them
# drones: an upright HDL-64E sees nothing above +2 degrees, so most drones are out of its view.
name: paper
dataset_version: "2"  # 2: no spheres (the paper names none); flights bounded
description: The paper's 1000 single-frame scenes (section 2), HDL-64E, 4:1 train/test.
seed: 2019
train_fraction: 0.8
sensor:
  model: hdl64e
  rotation_hz: 10.0
  mount: {height_m: 3.0}
  noise: {range_sigma_m: 0.02}
scene:
  field_size_m: 50.0
  trees: [1, 3]
  primitives: [1, 2]
  drones: [1, 4]
  primitive_kinds: [cube, cylinder, prism, pyramid, torus]  # the paper names no sphere
  drone_altitude_m: [0.5, 12.5]
  ground: false
groups:
  - name: scene
    scenario: static
    count: 1000
