"""The ``skyscan`` command line (the contract is in DESIGN.md).

Errors are one line on stderr and exit status 1; ``--verbose`` adds the traceback.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import traceback
from pathlib import Path

from skyscan.errors import SkyscanError
from skyscan.version import FORMAT_VERSION, __version__


def _cmd_info(args: argparse.Namespace) -> int:
    from .checks import at_least
    from .info import dataset_summary, format_summary

    at_least("--min-points", args.min_points, 0)
    summary = dataset_summary(Path(args.path), min_points=args.min_points)
    print(json.dumps(summary, indent=2) if args.json else format_summary(summary))
    return 0


def _cmd_validate(args: argparse.Namespace) -> int:
    from .info import run_validate

    ok, text = run_validate(Path(args.path), args.checksums)
    print(text, file=sys.stdout if ok else sys.stderr)
    return 0 if ok else 1


def _cmd_methods(args: argparse.Namespace) -> int:
    from skyscan.registry import methods

    regs = methods.registrations()
    problems = methods.problems()
    if not regs:
        print("no methods registered")
    for r in regs:
        print(f"{r.name:<24} {r.source}")
    for problem in problems.values():  # the others are listed all the same
        print(f"skyscan methods: error: {problem}", file=sys.stderr)
    return 1 if problems else 0


def _cmd_generate(args: argparse.Namespace) -> int:
    from .generate import run_generate

    return run_generate(args)


def _preset_names() -> list[str]:
    try:
        from ..generators.presets import preset_names

        return preset_names()
    except Exception:  # the help text must never fail
        return []


def _cmd_view(args: argparse.Namespace) -> int:
    from .view import run_view

    return run_view(args)


def _cmd_figures(args: argparse.Namespace) -> int:
    from .figures import run_figures

    return run_figures(args)


def _cmd_track(args: argparse.Namespace) -> int:
    from .track_protocol import run_track

    return run_track(args)


def _cmd_perf(args: argparse.Namespace) -> int:
    from .perf import run_perf

    return run_perf(args)


def _cmd_protocol(args: argparse.Namespace) -> int:
    from .protocol_cli import run_protocol_cli

    return run_protocol_cli(args)


class _Version(argparse.Action):
    """``--version``: the numeric platform is looked up only when asked for."""

    def __call__(self, parser, namespace, values, option_string=None):
        from .numerics import numeric_platform

        print(f"skyscan {__version__} (dataset format {FORMAT_VERSION}; numeric platform "
              f"{numeric_platform()})")
        parser.exit()


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="skyscan", description="Drone detection and tracking in "
                                "ground-based LiDAR: datasets, methods, metrics, benchmarks.")
    p.add_argument("--version", action=_Version, nargs=0,
                   help="show skyscan's version, the dataset format's and this machine's numeric "
                        "platform (datasets and runs agree bit for bit only within one), and exit")
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("-v", "--verbose", action="store_true", help="show tracebacks on errors")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    g = sub.add_parser("generate", parents=[common], help="generate a dataset from a preset or YAML",
                       epilog=f"presets: {', '.join(_preset_names())}")
    g.add_argument("config", metavar="PRESET|CONFIG.yaml")
    g.add_argument("--out", type=Path, help="output dataset folder (required unless --print-config)")
    g.add_argument("--print-config", action="store_true",
                   help="print the complete resolved config and the plan, write nothing")
    g.add_argument("--seed", type=int, default=None, help="root seed (default: the config's)")
    g.add_argument("--workers", type=int, default=None,
                   help="worker processes, >= 1 (default: one per core)")
    g.add_argument("--executor", choices=["local", "ray"], default="local")
    g.add_argument("--address", default=None, help="Ray cluster address (with --executor ray)")
    mode = g.add_mutually_exclusive_group()
    mode.add_argument("--overwrite", action="store_true", help="replace a non-empty output folder")
    mode.add_argument("--resume", action="store_true", help="complete an interrupted run")
    g.add_argument("--no-progress", action="store_true", help="no progress bar")
    g.set_defaults(func=_cmd_generate)

    i = sub.add_parser("info", parents=[common], help="what a dataset holds")
    i.add_argument("path", type=Path)
    i.add_argument("--json", action="store_true", help="machine-readable output")
    i.add_argument("--min-points", type=int, default=5,
                   help="points an object needs to count as scanned (default 5, RBNN's minimum)")
    i.set_defaults(func=_cmd_info)

    v = sub.add_parser("validate", parents=[common], help="check a dataset's structure and versions")
    v.add_argument("path", type=Path)
    v.add_argument("--checksums", action="store_true", help="also verify every file's sha256")
    v.set_defaults(func=_cmd_validate)

    m = sub.add_parser("methods", parents=[common], help="list registered methods")
    m.set_defaults(func=_cmd_methods)

    from .commands import add_bench_commands  # run, evaluate, bench, leaderboard

    add_bench_commands(sub, common)

    vw = sub.add_parser("view", parents=[common], help="open a dataset (and a run) in Rerun")
    vw.add_argument("path", type=Path, help="a dataset folder or one sequence .mcap")
    vw.add_argument("--run", type=Path, help="a run folder over that dataset: overlay its predictions")
    vw.add_argument("--save", type=Path, metavar="FILE.rrd",
                    help="write the recordings to this .rrd instead of spawning a viewer")
    vw.add_argument("--sequence", action="append", metavar="ID",
                    help="only this sequence (repeatable; default: all)")
    vw.add_argument("--no-progress", action="store_true", help="no progress bar")
    vw.set_defaults(func=_cmd_view)

    fg = sub.add_parser("figures", parents=[common], help="regenerate the README's figures (PNG)")
    fg.add_argument("--out", type=Path, default=Path("docs/figures"), help="folder for the PNGs")
    fg.add_argument("--only", nargs="*", metavar="NAME", help="only these figures (default: all)")
    fg.add_argument("--work", type=Path, default=Path("data/figures"),
                    help="where generated datasets and the trained detector are kept between calls")
    fg.add_argument("--no-progress", action="store_true", help="no progress bar")
    fg.set_defaults(func=_cmd_figures)

    from .interop.commands import add_parsers as add_interop_parsers

    add_interop_parsers(sub, common)

    tk = sub.add_parser("track", parents=[common], help="the tracking protocol: trackers over datasets, "
                        "continuity and MOT scores")
    tk.add_argument("datasets", nargs="+", type=Path, metavar="DATASET")
    tk.add_argument("--methods", nargs="+", default=["rbnn-voxnet-kf", "rbnn-voxnet-corr"])
    tk.add_argument("--detector", required=True, type=Path, help="detector checkpoint (trained if missing "
                    "and --train is given)")
    tk.add_argument("--train", type=Path, default=None, help="dataset whose train split trains the detector")
    tk.add_argument("--seed", type=int, default=0, help="detector training seed")
    tk.add_argument("--param", action="append", metavar="KEY=VALUE", help="a tracker parameter (repeatable)")
    tk.add_argument("--threshold-m", type=float, default=1.0, help="centre distance of a match (m)")
    tk.add_argument("--min-points", type=int, default=5, help="fewer returns than this: the drone is hidden")
    tk.add_argument("--json", type=Path, default=None, help="also write everything to this file")
    tk.set_defaults(func=_cmd_track)

    pr = sub.add_parser("protocol", parents=[common], help="detection protocols (paper, held-out, ablation) "
                        "and the segmentation sweep")
    pr.add_argument("which", choices=["paper", "held-out", "ablation", "segmentation"])
    pr.add_argument("--dataset", required=True, type=Path)
    pr.add_argument("--out", required=True, type=Path, help="results JSON")
    pr.add_argument("--methods", default="rbnn-voxnet,rbnn-features,rbnn-pointnet",
                    help="comma-separated registered methods (paper, held-out)")
    pr.add_argument("--set", action="append", default=[], metavar="[METHOD:]KEY=VALUE",
                    help="a method parameter (YAML value), for one method or all; repeatable")
    pr.add_argument("--shuffles", type=int, default=10, help="random splits (paper, ablation)")
    pr.add_argument("--repeats", type=int, default=3, help="training seeds (held-out)")
    pr.add_argument("--seed", type=int, default=0)
    pr.add_argument("--bootstrap", type=int, default=500, help="bootstrap resamples per split")
    pr.add_argument("--radii", default=None, help="comma-separated RBNN radii, m (segmentation)")
    pr.add_argument("--min-sizes", default=None, help="comma-separated minimum sizes (segmentation)")
    pr.set_defaults(func=_cmd_protocol)

    pf = sub.add_parser("perf", parents=[common], help="speed benchmarks")
    pf.add_argument("what", choices=["generate", "segment", "classify", "pipeline", "io", "memory", "workers",
                                    "pool"])
    pf.add_argument("--dataset", type=Path, default=None,
                    help="perf io / memory: read this dataset (default: generate a temporary one); perf "
                         "pipeline: track over it")
    pf.add_argument("--scans", type=int, default=None, help="how many scans to time")
    pf.add_argument("--repeat", type=int, default=None,
                    help="timed repetitions (interleaved; min / median / max reported; default 3)")
    pf.add_argument("--json", type=Path, default=None, help="also write the figures to this file")
    pf.add_argument("--subrays", type=int, default=None,
                    help="perf generate: a 2 mrad beam footprint of this many sub-rays (0 = off)")
    pf.add_argument("--detector", type=Path, default=None, help="detector checkpoint (perf pipeline)")
    pf.add_argument("--preset", default=None,
                    help="perf generate / workers / pool / memory: the preset (default paper)")
    pf.add_argument("--workers", type=int, default=None,
                    help="perf workers: compared with 1; perf pool / memory: the pool's size (default 2)")
    pf.set_defaults(func=_cmd_perf)
    return p


#: What to do after Ctrl-C, per command that leaves work to finish.
AFTER_INTERRUPT = {
    "generate": "; what was written is kept: rerun the command with --resume to complete it",
    "bench": "; finished jobs are kept: rerun the same command to do the rest",
    "run": "; the run folder is unfinished (no run.yaml): rerun the command",
}


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except SkyscanError as e:
        if args.verbose:
            traceback.print_exc()
        print(f"skyscan {args.command}: error: {e}", file=sys.stderr)
        return 1
    except BrokenPipeError:  # `skyscan info DS | head`: the reader left, nothing to report
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except OSError as e:  # one that no layer below turned into a SkyscanError
        if args.verbose:
            traceback.print_exc()
        where = f"{e.filename}: " if e.filename else ""
        print(f"skyscan {args.command}: error: {where}{e.strerror or e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"skyscan {args.command}: interrupted{AFTER_INTERRUPT.get(args.command, '')}", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
