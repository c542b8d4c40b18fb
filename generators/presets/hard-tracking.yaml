# hard-tracking: a drone and birds in the same sky. Each sequence has one or two drones of the hard
# preset's airframes flying nearly constant-velocity paths, and three to six birds around them
# (flapping birds meander and turn back towards the sensor, gliding ones circle on banked wings),
# with a balloon now and then, over the usual trees and primitives. A tracker must keep the drone's
# identity while birds cross it: a flapping body changes shape from frame to frame, a rigid one
# does not. A 128-beam +-22.5 degree sensor keeps both in view.
name: hard-tracking
dataset_version: "1"
description: Drones and birds in the same sky (flapping and gliding), among trees and primitives.
seed: 1415
train_fraction: 0.0
sensor:
  model: os128
  rotation_hz: 10.0
  mount: {height_m: 1.8}
scene:
  field_size_m: 60.0
  drones: [1, 2]
  drone_altitude_m: [3.0, 8.0]
  drone_span_m: [0.2, 2.0]
  airframes: [quadcopter, quadcopter, hexacopter, octocopter, fixed_wing, vtol]
  payload_fraction: 0.3
  landing_gear_fraction: 0.3
  drone_tilt_deg: [0.0, 20.0]
  trees: [1, 3]
  primitives: [1, 3]
  confusers:
    birds: [3, 6]
    bird_altitude_m: [3.0, 9.0]
    bird_speed_mps: [5.0, 14.0]
    keep_within_m: 25.0
    balloons: [0, 1]
    balloon_altitude_m: [3.0, 9.0]
    balloon_drift_mps: [0.5, 2.0]
groups:
  - name: birds-and-drones
    scenario: linear
    count: 10
    frames: 50
    motion: {speed_mps: [4.0, 12.0], range_m: [10.0, 25.0]}
