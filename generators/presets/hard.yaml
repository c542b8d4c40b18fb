# hard: the paper's layout (1000 single-frame scenes, the same field, sensor and split) with things in
# the sky the size of a drone. Drones vary like real ones (0.2-2 m spans; quad, hexa and octo
# multirotors, fixed wings and VTOL quadplanes, some with a payload or landing gear), and the scenes
# hold confusers at drone altitudes and ranges: birds (0.3-1.6 m wingspans, flapping or gliding),
# balloons, pole tops, signs and lamp heads on their poles, and loose branches at tree canopies.
# Calibrated (see the README) so that plain geometry of the ground-truth segments does not name
# the class: gradient boosting on extents, point count, range, height and PCA shape stays well
# below the paper's 0.99 ROC-AUC. Calibrated on seeds other than the one below.
name: hard
dataset_version: "1"
description: Drone-sized confusers (birds first) among the paper's scenes, varied airframes, HDL-64E, 4:1 train/test.
seed: 1414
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
  primitive_kinds: [cube, cylinder, prism, pyramid, torus, sphere]
  drone_altitude_m: [0.5, 12.5]
  drone_span_m: [0.2, 2.0]
  airframes: [quadcopter, quadcopter, hexacopter, octocopter, fixed_wing, vtol]
  payload_fraction: 0.3
  landing_gear_fraction: 0.3
  drone_tilt_deg: [0.0, 20.0]
  ground: false
  confusers:
    birds: [3, 8]
    bird_span_m: [0.3, 1.6]
    bird_altitude_m: [0.5, 12.5]
    balloons: [0, 2]
    balloon_altitude_m: [0.5, 12.5]
    mounted: [1, 3]
    mounted_height_m: [2.0, 6.0]
    branches: [0, 2]
groups:
  - name: scene
    scenario: static
    count: 1000
