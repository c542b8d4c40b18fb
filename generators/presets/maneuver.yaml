# maneuver: drones that turn, accelerate and climb - the nearly-constant-velocity model's hard case.
# A 128-beam +-22.5 degree sensor; the drones fly inside a 40 m field (every instant, see
# generators/motion.py), 1.5-4 m up and at least 6 m from the sensor, so that they stay in its view:
# the sensor's field of view, not the flight, decides what a tracker sees.
name: maneuver
dataset_version: "2"
description: Maneuvering drones (turns, accelerations, climbs) among trees and primitives, kept in view.
seed: 52
train_fraction: 0.0
sensor:
  model: os128
  rotation_hz: 10.0
  mount: {height_m: 1.8}
scene:
  field_size_m: 40.0
  sensor_clearance_m: 6.0
  drones: [1, 2]
  drone_altitude_m: [1.5, 4.0]
  drone_span_m: [0.5, 1.2]
  trees: [1, 2]
  primitives: [1, 3]
groups:
  - name: maneuver
    scenario: maneuver
    count: 10
    frames: 100
    motion: {speed_mps: [3.0, 8.0], range_m: [8.0, 16.0], turn_rate_dps: [20.0, 60.0], climb_mps: [0.3, 0.8]}
