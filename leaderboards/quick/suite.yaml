# The demo suite: `make demo` runs it end to end. Frozen: a change is a new version, never an edit
# Version 2 (2026-12-13): the paper and quick presets at dataset version 2; version 1 is in git history.
# Version 3 (2026-12-14): the quick preset at dataset version 3 (its flights and crossing observable,
# on an OS-128); version 2's report is in v2/.
# (skyscan.bench.suites.FROZEN holds this file's sha256).
suite: quick
version: 3
frozen: "2026-12-14"
description: >-
  The demo. Every registered method is fitted on the train split of the quick preset (240
  single-frame paper-like scenes) and run on its test split (60 scenes and five short sequences:
  two canopy passes, two straight flights, one crossing). Detection over every test cluster,
  tracking over the five sequences. Minutes on two cores.
datasets:
  quick: {preset: quick, dataset_version: "3", seeds: [1]}
protocol:
  match_threshold_m: 1.0
  min_points: 5
  sensor_rate_hz: 10.0
methods: ["*"]
method_seed: 0
tasks:
  - name: quick
    title: "quick: detection and tracking on the quick test split"
    train: {dataset: quick, split: train}
    test: {dataset: quick, split: test}
    columns: [detection.roc_auc, detection.pr_auc, detection.tpr_at_1pct_fpr, segmentation.drone_pq,
              tracking.coverage, tracking.longest_gap_s, tracking.id_switches, tracking.idf1,
              timing.frame_p95_ms, timing.realtime_factor]
    rank_by: detection.roc_auc
