# Detection and tracking against distance. Frozen: a change is a new version.
# Version 2 (2026-12-13): the paper and quick presets at dataset version 2; version 1 is in git history.
suite: range
version: 2
frozen: "2026-12-13"
description: >-
  How far out methods work. Detection: ROC-AUC per range bin on the paper preset's held-out test
  split. Tracking: a drone flying straight out from 5 m, level with the sensor, until the sensor
  loses it (range-sweep, 5 sequences), coverage per range bin.
datasets:
  paper: {preset: paper, dataset_version: "2", seeds: [2019]}
  sweep: {preset: range-sweep, dataset_version: "1", seeds: [54]}
protocol:
  match_threshold_m: 1.0
  min_points: 5
  sensor_rate_hz: 10.0
  range_bins_m: [0.0, 10.0, 20.0, 30.0, 50.0, 120.0]
  per_range: true
methods: ["*"]
method_seed: 0
tasks:
  - name: detection-range
    title: "Detection against range (held-out paper test split)"
    train: {dataset: paper, split: train}
    test: {dataset: paper, split: test}
    columns: [detection.roc_auc, detection.roc_auc_0-10m, detection.roc_auc_10-20m,
              detection.roc_auc_20-30m, detection.roc_auc_30-50m, detection.roc_auc_50-120m]
    rank_by: detection.roc_auc
  - name: range-sweep
    title: "Tracking against range (a drone flying outwards)"
    train: {dataset: paper, split: train}
    test: {dataset: sweep, split: all}
    columns: [tracking.coverage, tracking.coverage_0-10m, tracking.coverage_10-20m,
              tracking.coverage_20-30m, tracking.coverage_30-50m, tracking.coverage_50-120m]
    rank_by: tracking.coverage
