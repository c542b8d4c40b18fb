# The paper's reproduction (paper.md sections 4 and 5). Frozen: a change is a new version.
# Version 2 (2026-12-13): the paper and quick presets at dataset version 2; version 1 is in git history.
suite: paper
version: 2
frozen: "2026-12-13"
description: >-
  The paper's detection protocol on the paper preset (1000 single-frame scenes, HDL-64E): 10
  random shuffles of all scenes in the paper's proportions (27 % test, as 1000 of 3700 samples),
  then the dataset's own held-out split, whose test scenes use trees and airframes never seen in
  training. Tracking: the canopy pass (paper section 5.1), with the detector fitted on the paper
  train split.
datasets:
  paper: {preset: paper, dataset_version: "2", seeds: [2019]}
  canopy: {preset: canopy-pass, dataset_version: "1", seeds: [51]}
protocol:
  match_threshold_m: 1.0
  min_points: 5
  sensor_rate_hz: 10.0
methods: ["*"]
method_seed: 0
tasks:
  - name: shuffles
    title: "Detection, the paper's protocol: 10 random shuffles"
    train: {dataset: paper, split: train}
    test: {dataset: paper, split: test}
    shuffles: {count: 10, test_fraction: 0.27, seed: 2019}
    columns: [detection.roc_auc, detection.pr_auc, detection.tpr_at_1pct_fpr, timing.frame_p95_ms]
    rank_by: detection.roc_auc
  - name: held-out
    title: "Detection, held out: unseen trees and airframes in the test split"
    train: {dataset: paper, split: train}
    test: {dataset: paper, split: test}
    columns: [detection.roc_auc, detection.pr_auc, detection.tpr_at_1pct_fpr, segmentation.drone_pq,
              segmentation.drone_under_rate, timing.frame_p95_ms]
    rank_by: detection.roc_auc
  - name: canopy-pass
    title: "Tracking through the edge of a tree canopy (paper section 5.1)"
    train: {dataset: paper, split: train}
    test: {dataset: canopy, split: all}
    columns: [tracking.coverage, tracking.longest_gap_s, tracking.same_id_after_occlusion,
              tracking.id_switches, tracking.rmse_m, tracking.hota, timing.frame_p95_ms]
    rank_by: tracking.coverage
