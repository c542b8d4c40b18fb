"""``skyscan export ros2``, ``skyscan import ros2`` and ``skyscan import velodyne``."""

from __future__ import annotations

import argparse
import sys


def run_export_ros2(args: argparse.Namespace) -> int:
    from .ros2 import export_dataset

    bags = export_dataset(args.dataset, args.out)
    print(f"wrote {len(bags)} rosbag2 folder(s) under {args.out}", file=sys.stderr)
    return 0


def _report(manifest, out) -> int:
    frames = sum(s.frames for s in manifest.sequences)
    points = sum(s.points for s in manifest.sequences)
    print(f"wrote {out}: {len(manifest.sequences)} unlabelled sequence(s), {frames} frames, "
          f"{points} points", file=sys.stderr)
    return 0


def run_import_ros2(args: argparse.Namespace) -> int:
    from .ros2 import import_bags

    return _report(import_bags(args.bag_dir, args.topic, args.out, sensor=args.sensor,
                                   overwrite=args.overwrite), args.out)


def run_import_velodyne(args: argparse.Namespace) -> int:
    from .velodyne import import_pcap

    return _report(import_pcap(args.pcap, args.model, args.out, calibration=args.calibration,
                                   overwrite=args.overwrite, allow_truncated=args.allow_truncated),
                   args.out)


def add_parsers(sub, common: argparse.ArgumentParser) -> None:
    """The ``export`` and ``import`` command groups."""
    from pathlib import Path

    from .models import MODELS

    ex = sub.add_parser("export", parents=[common], help="write a dataset in another format")
    exs = ex.add_subparsers(dest="format", required=True, metavar="FORMAT")
    e = exs.add_parser("ros2", parents=[common], help="one rosbag2 (MCAP, CDR) per sequence")
    e.add_argument("dataset", type=Path)
    e.add_argument("--out", required=True, type=Path, help="folder for the bag folders")
    e.set_defaults(func=run_export_ros2)

    im = sub.add_parser("import", parents=[common], help="a real recording as an unlabelled dataset")
    ims = im.add_subparsers(dest="format", required=True, metavar="FORMAT")
    r = ims.add_parser("ros2", parents=[common], help="sensor_msgs/PointCloud2 from rosbag2 folders")
    r.add_argument("bag_dir", type=Path, help="a rosbag2 folder, or a folder of them")
    r.add_argument("--topic", required=True, help="the PointCloud2 topic, e.g. /velodyne_points")
    r.add_argument("--out", required=True, type=Path)
    r.add_argument("--sensor", default="unknown", help="sensor model name to record")
    r.add_argument("--overwrite", action="store_true", help="replace a skyscan dataset already in --out")
    r.set_defaults(func=run_import_ros2)
    v = ims.add_parser("velodyne", parents=[common], help="a Velodyne PCAP capture")
    v.add_argument("pcap", type=Path)
    v.add_argument("--model", required=True, choices=sorted(MODELS))
    v.add_argument("--calibration", type=Path, default=None,
                   help="a velodyne_pointcloud calibration YAML (default: the decoder's for the model)")
    v.add_argument("--out", required=True, type=Path)
    v.add_argument("--overwrite", action="store_true", help="replace a skyscan dataset already in --out")
    v.add_argument("--allow-truncated", action="store_true",
                   help="import a capture cut short (or cut to its snapshot length): its complete "
                        "packets, the damage said in the datasheet")
    v.set_defaults(func=run_import_velodyne)
