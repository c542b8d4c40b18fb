"""``skyscan generate``: a preset or YAML to a dataset folder, with a progress bar."""

from __future__ import annotations

import argparse
import sys
import time

from skyscan.config import dump_yaml
from skyscan.errors import ConfigError, OutputError
from ..generators.dataset import generate_dataset
from ..generators.presets import resolve

from .executors import make_executor
from .progress import progress


def check_args(args: argparse.Namespace) -> None:
    """The command line's own values, each refused with one line naming the option."""
    if args.seed is not None and args.seed < 0:
        raise ConfigError(f"--seed must be >= 0, got {args.seed}")
    if args.workers is not None and args.workers < 1:
        raise ConfigError(f"--workers must be >= 1, got {args.workers} (leave it out for one "
                          "worker per core)")
    if args.out is not None and args.out.exists() and not args.out.is_dir():
        raise OutputError(f"--out {args.out}: is a file, not a folder; give the dataset folder to "
                          "write")


def run_generate(args: argparse.Namespace) -> int:
    check_args(args)
    cfg, preset = resolve(args.config, seed=args.seed)
    if args.print_config:
        print(f"# {preset or args.config}: " + ", ".join(
            f"{g.name} {g.count} x {g.frames} frame(s) ({g.scenario}, {g.sensor.model})" for g in cfg.groups))
        print(dump_yaml(cfg), end="")
        return 0
    if args.out is None:
        raise ConfigError("skyscan generate needs --out DIR (or --print-config)")
    mode = "overwrite" if args.overwrite else "resume" if args.resume else "new"
    n = sum(g.count for g in cfg.groups)
    bar = progress(n, f"generate {cfg.name}", enabled=False if args.no_progress else None)

    def on_progress(done: int, total: int) -> None:
        bar.n = done
        bar.refresh()

    t0 = time.perf_counter()
    try:
        manifest = generate_dataset(cfg, args.out, preset=preset, mode=mode, workers=args.workers,
                                    executor=make_executor(args.executor, args.address),
                                    on_progress=on_progress)
    finally:
        bar.close()
    dt = time.perf_counter() - t0
    frames = sum(s.frames for s in manifest.sequences)
    points = sum(s.points for s in manifest.sequences)
    print(f"wrote {args.out}: {len(manifest.sequences)} sequences, {frames} frames, {points} points "
          f"in {dt:.1f} s (seed {cfg.seed})", file=sys.stderr)
    return 0
