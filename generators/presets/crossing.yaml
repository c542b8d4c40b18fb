# crossing: two or three drones whose paths cross above the field, 1.2 m apart in altitude - the
# association test. A wide dome sensor (-7 to +52 degrees) sees drones above the mount.
name: crossing
dataset_version: "1"
description: Two or three drones crossing paths above the field, seen by a dome sensor.
seed: 53
train_fraction: 0.0
sensor:
  model: dome64
  rotation_hz: 10.0
  mount: {height_m: 1.8}
scene:
  drone_altitude_m: [4.0, 10.0]
groups:
  - name: crossing
    scenario: crossing
    count: 10
    frames: 60
    motion: {speed_mps: [4.0, 10.0], range_m: [8.0, 20.0], drones: [2, 3]}
