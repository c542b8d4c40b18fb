"""The README's Python API example runs as written."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

from skyscan.bench.cli import main

README = Path(__file__).resolve().parent.parent / "README.md"


def _blocks(section: str) -> list[tuple[str, str]]:
    text = README.read_text()
    body = text[text.index(f"\n## {section}\n"):]
    body = body[:body.index("\n## ", 1)]
    return re.findall(r"```(\w*)\n(.*?)```", body, flags=re.S)


def test_readme_api_example_runs_as_written(tmp_path: Path, monkeypatch, capsys):
    (shell, command), (lang, code) = _blocks("Python API")[:2]
    assert (shell, lang) == ("", "python")
    monkeypatch.chdir(tmp_path)
    argv = shlex.split(command.strip())
    assert argv[0] == "skyscan" and main(argv[1:] + ["--workers", "1", "--no-progress"]) == 0
    exec(compile(code, str(README), "exec"), {"__name__": "readme"})
    out = capsys.readouterr().out
    assert "Dataset('data/tiny', 5 sequences, 9 frames)" in out
    assert "linear-00000" in out and "drone" in out
    assert "torch.Size([" in out
