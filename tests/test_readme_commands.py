"""Every `skyscan ...` command the README shows names a real command and real options.

The README has ~100 command lines: worked examples (which must parse as written) and usage lines
with placeholders (`DIR`, `[--seed N]`, `paper|held-out`), whose options must each exist on the
command they are shown with. A renamed or removed option then fails here, not in a reader's shell.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import re
import shlex
from pathlib import Path

import pytest

from skyscan.bench.cli import build_parser

README = Path(__file__).resolve().parent.parent / "README.md"


def readme_commands(text: str) -> tuple[list[str], list[str]]:
    """The `skyscan ...` commands of the code blocks, and those of the inline code spans.

    In a block, a line ending in a backslash or followed by an indented ``[`` or ``--`` line goes
    on there; a comment (`` # ...``) and a side note (a second command or a parenthesis after 4 or
    more spaces) are cut off; runs of spaces count as one.
    """
    blocks: list[str] = []
    for body in re.findall(r"```\w*\n(.*?)```", text, flags=re.S):
        previous = False
        for line in re.sub(r"\\\n", " ", body).splitlines():
            if previous and re.match(r"\s+(\[|--)", line):
                blocks[-1] += " " + line.strip()
                continue
            previous = False
            for piece in re.split(r"\s{4,}(?=skyscan |\()", line.strip()):
                piece = re.split(r"\s#\s", piece)[0]
                if piece.startswith("skyscan "):
                    blocks.append(piece)
                    previous = True
    spans = re.findall(r"`(skyscan [^`]+)`", text.replace("\n", " "))
    def tidy(commands):
        return sorted({" ".join(c.split()) for c in commands})
    return tidy(blocks), tidy(spans)


BLOCKS, SPANS = readme_commands(README.read_text())
COMMANDS = sorted(set(BLOCKS) | set(SPANS))
USAGE = re.compile(r"[\[\]|…]|\.\.\.|\b[A-Z][A-Z0-9_]*(?:\.[a-z]+)?\b")  # usage syntax, placeholders
#: Worked examples: the code blocks' commands and the spans' with an option (prose names commands
#: without their arguments: "`skyscan bench quick` resumes"), usage lines left out.
EXAMPLES = [c for c in COMMANDS if not USAGE.search(c) and (c in BLOCKS or " -" in c)]


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def command_parser(argv: list[str]) -> tuple[argparse.ArgumentParser, list[str]]:
    """The (sub)parser that the leading words of ``argv`` select, and the words it took."""
    parser, path = build_parser(), []
    for word in argv:
        sub = _subparsers(parser).get(word)
        if sub is None:
            break
        parser, path = sub, path + [word]
    return parser, path


def _options(parser: argparse.ArgumentParser) -> set[str]:
    return {s for a in parser._actions for s in a.option_strings}


def test_the_readme_shows_commands():
    assert len(COMMANDS) >= 80
    assert len(EXAMPLES) >= 40


def test_the_extraction_reads_usage_lines_and_continuations():
    text = ("```\nskyscan info PATH [--json]      skyscan validate PATH\n"
            "skyscan generate P --out D\n      [--seed N]\n"
            "skyscan protocol paper    --out p.json    # a comment\n"
            "skyscan track a b \\\n  --detector d.pt    (a side note\n```\nand `skyscan methods`.")
    assert readme_commands(text) == (
        ["skyscan generate P --out D [--seed N]", "skyscan info PATH [--json]",
         "skyscan protocol paper --out p.json", "skyscan track a b --detector d.pt",
         "skyscan validate PATH"],
        ["skyscan methods"])


@pytest.mark.parametrize("command", COMMANDS)
def test_a_readme_command_names_a_real_command_and_real_options(command):
    words = shlex.split(command)[1:]
    words = words[:next((i for i, w in enumerate(words) if w in ("&&", "|", ";", ">")), len(words))]
    parser, path = command_parser(words)
    assert path or all(w.startswith("-") for w in words), f"{command!r}: no such skyscan command"
    known = _options(parser)
    for word in words[len(path):]:
        for flag in re.findall(r"(?<![\w-])--?[a-z][\w-]*", word):
            assert flag in known, f"{command!r}: 'skyscan {' '.join(path)}' has no option {flag}"


@pytest.mark.parametrize("command", EXAMPLES)
def test_a_readme_example_parses_as_written(command):
    words = shlex.split(command)[1:]
    words = words[:next((i for i, w in enumerate(words) if w in ("&&", "|", ";", ">")), len(words))]
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            build_parser().parse_args(words)
        except SystemExit as e:
            assert e.code == 0, f"{command!r}: {err.getvalue().strip()}"
