"""The ``run``, ``evaluate``, ``bench`` and ``leaderboard`` subcommands of the ``skyscan`` CLI.

Thin: parse, call the harness, print. The work lives in :mod:`.run`, :mod:`.evaluate`,
:mod:`.jobs` and :mod:`.leaderboard`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _params(pairs: list[str] | None) -> dict:
    """``--param KEY=VALUE`` pairs (values as :func:`~skyscan.bench.checks.parse_value` reads them)."""
    from .checks import key_values

    return key_values(pairs, "--param")


def run_cmd(args: argparse.Namespace) -> int:
    from .checks import at_least
    from .run import RUN_FILE, RunExistsError, RunSpec, run_method

    at_least("--seed", args.seed, 0)
    if (args.out / RUN_FILE).is_file() and not args.overwrite:
        raise RunExistsError(f"{args.out}: holds a finished run; pass --overwrite to replace it")
    spec = RunSpec(method=args.method, dataset=args.dataset, out=args.out, params=_params(args.param),
                   seed=args.seed, train_dataset=args.train_dataset,
                   test_sequences=tuple(args.sequences) if args.sequences else None)
    record = run_method(spec, show_progress=None)
    print(f"wrote {args.out}: {args.method} on {len(record['dataset']['sequences'])} sequences, "
          f"{record['frames']} frames (fit {record['train']['fit_s']:.1f} s on "
          f"{len(record['train']['sequences'])} sequences)", file=sys.stderr)
    return 0


def evaluate_cmd(args: argparse.Namespace) -> int:
    from .evaluate import METRICS_FILE, evaluate_run

    doc = evaluate_run(args.run_dir, dataset=args.dataset)
    print(f"wrote {args.run_dir / METRICS_FILE}")
    for section, metrics in doc.items():
        if section in ("meta", "curves"):
            continue
        if metrics.get("available") is False:
            print(f"{section}: unavailable ({metrics['reason']})")
            continue
        parts = [f"{k} {v['value']:.4g}" for k, v in metrics.items()
                 if isinstance(v, dict) and v.get("value") is not None][:8]
        print(f"{section}: " + ", ".join(parts))
    return 0


def bench_cmd(args: argparse.Namespace) -> int:
    from .executors import make_executor
    from .jobs import run_suite
    from .suites import load_suite

    loaded = load_suite(args.suite, allow_unfrozen=args.unfrozen)
    executor = make_executor(args.executor, args.address, start_method="spawn")
    statuses = run_suite(loaded, args.out, only=args.methods, executor=executor, workers=args.workers,
                         data_dir=args.data_dir, tasks=args.tasks)
    failed = [s for s in statuses if s["status"] != "done"]
    print(f"{len(statuses) - len(failed)} of {len(statuses)} jobs done, {len(failed)} failed; results in "
          f"{args.out} (next: skyscan leaderboard {args.out} --out leaderboards/{loaded.suite.suite})")
    return 0


def leaderboard_cmd(args: argparse.Namespace) -> int:
    from .leaderboard import markdown_table, write_leaderboard

    data = write_leaderboard(args.results_dir, args.out)
    for task in data["tasks"]:
        print(f"\n{task['title']} (ranked by {task['rank_by']})\n")
        print(markdown_table(task) if task["rows"] else "(not run in these results)")
    print(f"\nleaderboard: {args.out / 'README.md'}\npage:        {(args.out / 'index.html').resolve()}")
    return 0


def add_bench_commands(sub: argparse._SubParsersAction, common: argparse.ArgumentParser) -> None:
    """Add the four subcommands to the ``skyscan`` parser."""
    r = sub.add_parser("run", parents=[common], help="run a method over a dataset")
    r.add_argument("method")
    r.add_argument("--dataset", required=True, type=Path, help="the test dataset")
    r.add_argument("--out", required=True, type=Path, help="the run folder to write")
    r.add_argument("--train-dataset", type=Path, default=None,
                   help="fit on this dataset's train split (default: --dataset's)")
    r.add_argument("--sequences", nargs="+", default=None,
                   help="test these sequences (default: the test split)")
    r.add_argument("--param", action="append", metavar="KEY=VALUE", help="a method parameter")
    r.add_argument("--seed", type=int, default=0, help="the method's seed (default 0)")
    r.add_argument("--overwrite", action="store_true", help="replace a finished run in --out")
    r.set_defaults(func=run_cmd)

    e = sub.add_parser("evaluate", parents=[common], help="score a run folder")
    e.add_argument("run_dir", type=Path)
    e.add_argument("--dataset", type=Path, default=None, help="the dataset, if it moved since the run")
    e.set_defaults(func=evaluate_cmd)

    b = sub.add_parser("bench", parents=[common], help="run a frozen suite (resumes when rerun)")
    b.add_argument("suite", help="a suite name (leaderboards/<suite>/suite.yaml) or a suite.yaml path")
    b.add_argument("--out", required=True, type=Path)
    b.add_argument("--methods", nargs="*", help="only these methods")
    b.add_argument("--tasks", nargs="*", help="only these tasks of the suite")
    b.add_argument("--executor", choices=["local", "ray"], default="local")
    b.add_argument("--address", default=None, help="Ray cluster address HOST:PORT (with --executor ray)")
    b.add_argument("--workers", type=int, default=None, help="parallel jobs (default: cores)")
    b.add_argument("--data-dir", type=Path, default=None,
                   help="where datasets are generated or reused (default: OUT/datasets)")
    b.add_argument("--unfrozen", action="store_true", help="allow a draft suite that is not frozen")
    b.set_defaults(func=bench_cmd)

    lb = sub.add_parser("leaderboard", parents=[common], help="render a suite's results")
    lb.add_argument("results_dir", type=Path)
    lb.add_argument("--out", required=True, type=Path)
    lb.set_defaults(func=leaderboard_cmd)
