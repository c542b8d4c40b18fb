# maneuver: drones that turn, accelerate and climb - the nearly-constant-velocity model's hard case.
# A 128-beam +-22.5 degree sensor keeps climbing drones in view.
name: maneuver
dataset_version: "1"
description: Maneuvering drones (turns, accelerations, climbs) among trees and primitives.
seed: 52
train_fraction: 0.0
sensor:
  model: os128
  rotation_hz: 10.0
  mount: {height_m: 1.8}
scene:
  drones: [1, 2]
  drone_altitude_m: [3.0, 8.0]
  trees: [1, 3]
  primitives: [1, 3]
groups:
  - name: maneuver
    scenario: maneuver
    count: 10
    frames: 100
    motion: {speed_mps: [4.0, 10.0], range_m: [12.0, 25.0], turn_rate_dps: [20.0, 60.0]}
