"""The ``skyscan protocol`` command: argument parsing and printing around :mod:`.protocol`."""

from __future__ import annotations

import argparse
import sys

from .checks import at_least, output_file, parse_value
from .protocol import ProtocolError, run
from .segsweep import run_sweep


def parse_sets(items: list[str], methods: list[str]) -> dict[str, dict]:
    """``[METHOD:]KEY=VALUE`` items -> per-method parameter dicts (values parsed as YAML)."""
    out: dict[str, dict] = {m: {} for m in methods}
    for item in items:
        target, _, assign = item.rpartition(":") if ":" in item.split("=", 1)[0] else ("", "", item)
        key, eq, value = assign.partition("=")
        if not eq or not key:
            raise ProtocolError(f"--set {item!r}: expected [METHOD:]KEY=VALUE")
        for m in ([target] if target else methods):
            if m not in out:
                raise ProtocolError(f"--set {item!r}: method {m!r} is not among {', '.join(methods)}")
            out[m][key] = parse_value(value, f"--set {item!r}")
    return out


def parse_list(option: str, text: str, kind: type, what: str) -> tuple:
    """``text`` split at commas into positive ``kind`` values; :class:`ProtocolError` naming the
    option and the value otherwise."""
    out = []
    for v in text.split(","):
        try:
            x = kind(v)
        except ValueError:
            raise ProtocolError(f"{option} {text!r}: {v!r} is not {what}") from None
        if not x > 0:
            raise ProtocolError(f"{option} {text!r}: {v!r} must be > 0")
        out.append(x)
    return tuple(out)


def run_protocol_cli(args: argparse.Namespace) -> int:
    log = lambda msg: print(msg, file=sys.stderr, flush=True)  # noqa: E731
    for flag, value, least in (("--shuffles", args.shuffles, 1), ("--repeats", args.repeats, 1),
                               ("--bootstrap", args.bootstrap, 0), ("--seed", args.seed, 0)):
        at_least(flag, value, least)
    output_file("--out", args.out, parent_must_exist=False)  # its folders are made, at the end
    names = [m for m in args.methods.split(",") if m]
    if args.which == "segmentation":
        kw = {}
        if args.radii:
            kw["radii"] = parse_list("--radii", args.radii, float, "a radius in m")
        if args.min_sizes:
            kw["min_sizes"] = parse_list("--min-sizes", args.min_sizes, int, "a whole number of points")
        run_sweep(args.dataset, args.out, log=log, **kw)
    else:
        if args.which == "ablation":
            names = ["rbnn-voxnet"]
        params = parse_sets(args.set, names)
        run(args.which, args.dataset, args.out, names, params, shuffles=args.shuffles, repeats=args.repeats,
            seed=args.seed, boot=args.bootstrap, log=log)
    print(f"wrote {args.out}")
    return 0
