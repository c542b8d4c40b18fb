"""Mutation sweep: does a test fail when the code it names breaks?

``python -m skyscan.bench.mutants FILE --tests TEST [TEST ...] [--n N | --all] [--seed S]``

Each mutant is one small change to ``FILE``, made through its syntax tree: a comparison turned
(``<`` to ``<=``, ``==`` to ``!=``, ``in`` to ``not in``, ...), an arithmetic or bitwise operator
swapped (``+`` / ``-``, ``*`` / ``/``, ...), ``and`` / ``or`` swapped, a ``not`` or unary minus
dropped, a number moved (an integer by 1, a float by half), a boolean flipped, an ``if``'s test
negated. Docstrings and type annotations are left alone. For each mutant the file is rewritten,
the named tests run (``pytest -x``), and the file is put back; a mutant the tests pass on
*survived* (one under which they hang past ``--timeout`` is counted apart, as caught). Run it from
the root of a git checkout whose package is installed from that checkout (``pip install -e .``);
``FILE`` must have no uncommitted changes, so that ``git checkout FILE`` undoes a sweep that was
killed mid-mutant.

A survivor is either a gap in the tests or an *equivalent* mutant (a change no behaviour can show:
a cache's size, a margin that only costs speed, a sign under a square): each needs a look. The
counts for the project's own modules are in ``docs/notes/issue-13.md`` ("Round 10").
"""

from __future__ import annotations

import argparse
import ast
import json
import random
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

from skyscan.errors import ConfigError

from .checks import at_least, output_file, positive_finite

_CMP = {ast.Lt: ast.LtE, ast.LtE: ast.Lt, ast.Gt: ast.GtE, ast.GtE: ast.Gt, ast.Eq: ast.NotEq,
        ast.NotEq: ast.Eq, ast.Is: ast.IsNot, ast.IsNot: ast.Is, ast.In: ast.NotIn, ast.NotIn: ast.In}
_BIN = {ast.Add: ast.Sub, ast.Sub: ast.Add, ast.Mult: ast.Div, ast.Div: ast.Mult, ast.FloorDiv: ast.Mult,
        ast.Mod: ast.FloorDiv, ast.Pow: ast.Mult, ast.BitAnd: ast.BitOr, ast.BitOr: ast.BitAnd,
        ast.LShift: ast.RShift, ast.RShift: ast.LShift}


class MutantError(Exception):
    """A sweep that cannot start (a dirty file, tests failing before any change)."""


@dataclass(frozen=True)
class Outcome:
    """One mutant and what the tests made of it (``killed``, ``survived`` or ``timeout``)."""

    site: int
    line: int
    function: str
    kind: str
    before: str
    after: str
    result: str
    seconds: float


def _untouchable(tree: ast.AST) -> set[int]:
    """ids of the nodes inside docstrings and annotations (mutating them changes no behaviour)."""
    out: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant):
                out.add(id(first.value))
        annotations = []
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            a = node.args
            annotations = [node.returns] + [arg.annotation for arg in
                                            a.posonlyargs + a.args + a.kwonlyargs + [a.vararg, a.kwarg] if arg]
        elif isinstance(node, ast.AnnAssign):
            annotations = [node.annotation]
        for ann in annotations:
            if ann is not None:
                out.update(id(n) for n in ast.walk(ann))
    return out


def sites(tree: ast.AST) -> list[tuple[str, ast.AST, int]]:
    """Every (kind, node, operand index) that can be mutated, in ``ast.walk`` order."""
    skip = _untouchable(tree)
    out: list[tuple[str, ast.AST, int]] = []
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Compare):
            out += [("compare", node, i) for i, op in enumerate(node.ops) if type(op) in _CMP]
        elif isinstance(node, (ast.BinOp, ast.AugAssign)) and type(node.op) in _BIN:
            out.append(("operator", node, 0))
        elif isinstance(node, ast.BoolOp):
            out.append(("boolean", node, 0))
        elif isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.Not, ast.USub)):
            out.append(("unary", node, 0))
        elif isinstance(node, ast.Constant) and type(node.value) in (int, float):
            out.append(("number", node, 0))
        elif isinstance(node, ast.Constant) and type(node.value) is bool:
            out.append(("bool", node, 0))
        elif isinstance(node, ast.If):
            out.append(("if", node, 0))
    return out


class _Drop(ast.NodeTransformer):
    def __init__(self, target: ast.AST):
        self.target = target

    def visit_UnaryOp(self, node: ast.UnaryOp) -> ast.AST:
        self.generic_visit(node)
        return node.operand if node is self.target else node


def mutate(source: str, site: int) -> tuple[str, Outcome]:
    """``source`` with mutation ``site`` (an index into :func:`sites`) applied, and what it is
    (the outcome's ``result`` still empty)."""
    tree = ast.parse(source)
    kind, node, i = sites(tree)[site]
    function = next((f.name for f in ast.walk(tree) if isinstance(f, (ast.FunctionDef, ast.AsyncFunctionDef))
                     and any(n is node for n in ast.walk(f))), "<module>")
    before = ast.unparse(node)
    if kind == "compare":
        node.ops[i] = _CMP[type(node.ops[i])]()
    elif kind == "operator":
        node.op = _BIN[type(node.op)]()
    elif kind == "boolean":
        node.op = ast.Or() if isinstance(node.op, ast.And) else ast.And()
    elif kind == "number":
        node.value = node.value + 1 if isinstance(node.value, int) else (node.value * 1.5 if node.value else 1.0)
    elif kind == "bool":
        node.value = not node.value
    elif kind == "if":
        node.test = ast.UnaryOp(op=ast.Not(), operand=node.test)
    after = "(dropped)" if kind == "unary" else ast.unparse(node)
    if kind == "unary":
        tree = _Drop(node).visit(tree)
    return ast.unparse(tree), Outcome(site, getattr(node, "lineno", 0), function, kind, before, after, "", 0.0)


def _pytest(tests: list[str], timeout: float) -> str:
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", "-o", "addopts=", *tests]
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return "timeout"
    return "survived" if done.returncode == 0 else "killed"


def _check_clean(path: Path) -> None:
    try:
        dirty = subprocess.run(["git", "status", "--porcelain", "--", str(path)], capture_output=True,
                               text=True, check=True, cwd=path.parent).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        raise MutantError(f"{path}: not in a git checkout (a killed sweep could not be undone)") from None
    if dirty:
        raise MutantError(f"{path}: has uncommitted changes; commit or stash them first "
                          "(a killed sweep is undone with 'git checkout FILE')")


def sweep(path: Path, tests: list[str], count: int | None = None, seed: int = 0, timeout: float = 300.0,
          on_outcome: Callable[[Outcome], None] | None = None) -> list[Outcome]:
    """Run ``tests`` on mutants of ``path`` (``count`` of them drawn with ``seed``, all if None),
    calling ``on_outcome`` as each one ends; the file is put back byte for byte after each one and
    however the sweep ends."""
    path = Path(path)
    _check_clean(path)
    source = path.read_text()
    try:
        tree = ast.parse(source)
    except SyntaxError as e:
        raise MutantError(f"{path}: not Python ({e.msg}, line {e.lineno})") from None
    order = list(range(len(sites(tree))))
    random.Random(seed).shuffle(order)
    if count is not None:
        order = order[:count]
    out = []
    try:
        path.write_text(ast.unparse(tree))  # the baseline: the file as every mutant prints it
        if _pytest(tests, timeout) != "survived":
            raise MutantError(f"{' '.join(tests)} fail (or time out) on {path} before any change")
        for site in order:
            text, outcome = mutate(source, site)
            path.write_text(text)
            start = time.perf_counter()
            result = _pytest(tests, timeout)
            outcome = Outcome(**{**asdict(outcome), "result": result,
                                 "seconds": round(time.perf_counter() - start, 1)})
            out.append(outcome)
            if on_outcome is not None:
                on_outcome(outcome)
    finally:
        path.write_text(source)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m skyscan.bench.mutants", description=__doc__.split("\n\n")[0])
    ap.add_argument("file", type=Path, help="the Python file to mutate")
    ap.add_argument("--tests", nargs="+", required=True, help="pytest arguments: the tests that should notice")
    ap.add_argument("--n", type=int, default=30, help="mutants drawn at random (default 30)")
    ap.add_argument("--all", action="store_true", help="every mutant, not a sample")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--timeout", type=float, default=300.0, help="seconds per test run (default 300)")
    ap.add_argument("--json", type=Path, help="append one JSON line per mutant to this file")
    args = ap.parse_args(argv)

    def done(o: Outcome) -> None:  # said and kept as each mutant ends: a killed sweep loses nothing
        print(f"{o.result:8s} {args.file.name}:{o.line} {o.function}: {o.kind} {o.before[:70]!r} -> "
              f"{o.after[:70]!r}", flush=True)
        if args.json:
            with open(args.json, "a") as f:
                f.write(json.dumps(asdict(o)) + "\n")

    try:
        if not args.file.is_file():
            raise MutantError(f"{args.file}: no such file")
        at_least("--n", args.n, 1)
        positive_finite("--timeout", args.timeout)
        output_file("--json", args.json)
        out = sweep(args.file, args.tests, None if args.all else args.n, args.seed, args.timeout, done)
    except (MutantError, ConfigError) as e:
        print(f"mutants: {e}", file=sys.stderr)
        return 2
    count = {r: sum(o.result == r for o in out) for r in ("killed", "timeout", "survived")}
    print(f"{args.file}: {len(out)} mutants, {count['killed']} killed, {count['timeout']} timed out "
          f"(the tests hung: also caught), {count['survived']} survived")
    return 0


if __name__ == "__main__":
    sys.exit(main())
