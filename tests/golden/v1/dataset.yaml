name: handmade
dataset_version: '1'
format_version: 1.0.0
skyscan_version: 0.1.0
seed: 7
preset: handmade
config:
  handmade: true
splits:
  train:
  - seq000
  test:
  - seq001
sequences:
- id: seq000
  file: seq000.mcap
  frames: 2
  points: 80
  sha256: 76ecd95b19d40bb0504699f6542474c974dec9cb47bb18d44703f54d8573268a
- id: seq001
  file: seq001.mcap
  frames: 2
  points: 80
  sha256: bbd723e2b0be06fea8598a687c0489bf097463946e5e2bfb1637670702bf7a11
