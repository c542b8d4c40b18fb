# Tracking past the paper: the canopy pass, maneuvers and crossings, several seeds each.
# Frozen: a change is a new version.
# Version 2 (2026-12-14): the detector trains on the paper preset at dataset version 2 (version 1
# pinned paper version 1, which the preset no longer generates); version 1's report is in v1/.
suite: tracking
version: 2
frozen: "2026-12-14"
description: >-
  Every registered method, its detector fitted on the paper train split, tracks drones in three
  scenarios over three generator seeds each: the canopy pass (partial and full occlusion by
  leaves), maneuvers (turns, accelerations, climbs) and crossings (two or three drones whose paths
  cross). Mean and 95 % interval over the seeds.
datasets:
  paper: {preset: paper, dataset_version: "2", seeds: [2019]}
  canopy: {preset: canopy-pass, dataset_version: "1", seeds: [51, 61, 71]}
  maneuver: {preset: maneuver, dataset_version: "2", seeds: [52, 62, 72]}
  crossing: {preset: crossing, dataset_version: "2", seeds: [53, 63, 73]}
protocol:
  match_threshold_m: 1.0
  min_points: 5
  sensor_rate_hz: 10.0
methods: ["*"]
method_seed: 0
tasks:
  - name: canopy-pass
    title: "Canopy pass, 3 seeds"
    train: {dataset: paper, split: train}
    test: {dataset: canopy, split: all}
    columns: [tracking.coverage, tracking.longest_gap_s, tracking.same_id_after_occlusion,
              tracking.id_switches, tracking.rmse_m, tracking.hota, timing.frame_p95_ms]
    rank_by: tracking.coverage
  - name: maneuver
    title: "Maneuvering drones, 3 seeds"
    train: {dataset: paper, split: train}
    test: {dataset: maneuver, split: all}
    columns: [tracking.coverage, tracking.longest_gap_s, tracking.id_switches, tracking.rmse_m,
              tracking.mota, tracking.idf1, tracking.hota, timing.frame_p95_ms]
    rank_by: tracking.hota
  - name: crossing
    title: "Crossing drones, 3 seeds"
    train: {dataset: paper, split: train}
    test: {dataset: crossing, split: all}
    columns: [tracking.coverage, tracking.id_switches, tracking.fragmentations, tracking.mota,
              tracking.idf1, tracking.hota, timing.frame_p95_ms]
    rank_by: tracking.idf1
