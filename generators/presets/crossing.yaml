# crossing: two or three drones whose straight paths cross, 1 m apart in altitude - the association
# test. A 128-beam +-22.5 degree sensor (0.35 degrees between beams: a drone 15 m away is crossed by
# a beam every 9 cm); the paths stay inside the 50 m field and 6 m from the sensor, and the drones
# fly 2-5 m up, inside its view.
name: crossing
dataset_version: "2"
description: Two or three drones crossing paths, 1 m apart in altitude, kept in view.
seed: 53
train_fraction: 0.0
sensor:
  model: os128
  rotation_hz: 10.0
  mount: {height_m: 1.8}
scene:
  sensor_clearance_m: 6.0
  drone_altitude_m: [2.0, 3.0]
  drone_span_m: [0.5, 1.2]
  trees: [1, 2]
  primitives: [1, 2]
groups:
  - name: crossing
    scenario: crossing
    count: 10
    frames: 60
    motion: {speed_mps: [2.0, 5.0], range_m: [10.0, 15.0], drones: [2, 3], crossing_altitude_gap_m: 1.0}
