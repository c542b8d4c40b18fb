# Detection with drone-sized confusers (issue 14): the hard preset. Frozen: a change is a new version.
suite: hard
version: 1
frozen: "2026-12-13"
description: >-
  The hard preset (paper's layout, 1000 single-frame scenes, HDL-64E) with birds, balloons, pole
  tops, signs, lamp heads and branches at drone heights and drones of 0.2-2 m in five airframes.
  Every detector is fitted on the train split and scored on the held-out test split, whose trees,
  airframes and birds come from pools never seen in training. Trackers are not ranked here: the
  scenes are single frames (hard-tracking is their benchmark).
datasets:
  hard: {preset: hard, dataset_version: "1", seeds: [1414]}
protocol:
  match_threshold_m: 1.0
  min_points: 5
  sensor_rate_hz: 10.0
methods: ["rbnn-voxnet", "rbnn-features", "rbnn-pointnet", "grid-gauss"]
method_seed: 0
tasks:
  - name: held-out
    title: "Detection among confusers, held out: unseen trees, airframes and birds in the test split"
    train: {dataset: hard, split: train}
    test: {dataset: hard, split: test}
    columns: [detection.roc_auc, detection.pr_auc, detection.tpr_at_1pct_fpr, segmentation.drone_pq,
              timing.frame_p95_ms]
    rank_by: detection.roc_auc
