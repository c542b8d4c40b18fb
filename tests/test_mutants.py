"""The mutation sweep tool (``python -m skyscan.bench.mutants``) on a hand-made module."""

from __future__ import annotations

import ast
import json
import subprocess

import pytest

from skyscan.bench import mutants

MODULE = '''"""A docstring with 1 number."""


def add(a: int, b: int | None = 1) -> int | float:
    return a + b


def untested(x):
    return x > 1
'''


def test_sites_skip_docstrings_and_annotations():
    kinds = [k for k, _, _ in mutants.sites(ast.parse(MODULE))]
    assert sorted(kinds) == ["compare", "number", "number", "operator"]  # b's default 1, x > 1's 1
    text, outcome = mutants.mutate(MODULE, kinds.index("operator"))
    assert "return a - b" in text and (outcome.function, outcome.before, outcome.after) == ("add", "a + b", "a - b")
    text, outcome = mutants.mutate(MODULE, kinds.index("compare"))
    assert "return x >= 1" in text and outcome.line == 9


@pytest.fixture
def repo(tmp_path):
    (tmp_path / "calc.py").write_text(MODULE)
    (tmp_path / "test_calc.py").write_text("from calc import add\n\n\ndef test_add():\n    assert add(2, 3) == 5\n")
    for cmd in (["init", "-q"], ["add", "."], ["-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "x"]):
        subprocess.run(["git", *cmd], cwd=tmp_path, check=True)
    return tmp_path


def test_a_sweep_kills_what_a_test_holds_and_puts_the_file_back(repo, monkeypatch):
    monkeypatch.chdir(repo)
    seen = []
    out = mutants.sweep(repo / "calc.py", ["test_calc.py"], on_outcome=seen.append)
    assert {(o.function, o.kind, o.result) for o in out} == {
        ("add", "operator", "killed"), ("add", "number", "survived"),  # the default is never used
        ("untested", "compare", "survived"), ("untested", "number", "survived")}
    assert len(seen) == 4 and (repo / "calc.py").read_text() == MODULE


def test_a_dirty_file_or_failing_tests_stop_the_sweep_before_any_mutant(repo, monkeypatch, capsys):
    monkeypatch.chdir(repo)
    (repo / "test_calc.py").write_text("def test_no():\n    assert False\n")
    assert mutants.main(["calc.py", "--tests", "test_calc.py", "--all"]) == 2
    assert "test_calc.py fail (or time out) on calc.py before any change" in capsys.readouterr().err
    assert (repo / "calc.py").read_text() == MODULE
    (repo / "calc.py").write_text(MODULE + "\n")
    assert mutants.main(["calc.py", "--tests", "test_calc.py"]) == 2
    assert "calc.py: has uncommitted changes" in capsys.readouterr().err
    assert mutants.main(["nope.py", "--tests", "test_calc.py"]) == 2
    assert "nope.py: no such file" in capsys.readouterr().err


def test_the_command_keeps_each_outcome_as_it_ends_and_refuses_bad_options(repo, monkeypatch, capsys):
    monkeypatch.chdir(repo)
    assert mutants.main(["calc.py", "--tests", "test_calc.py", "--all", "--json", "out.jsonl"]) == 0
    rows = [json.loads(line) for line in (repo / "out.jsonl").read_text().splitlines()]
    assert sorted(r["result"] for r in rows) == ["killed", "survived", "survived", "survived"]
    assert "4 mutants, 1 killed, 0 timed out" in capsys.readouterr().out
    for argv, message in ((["--json", "."], "--json .: is a folder"), (["--timeout", "0"], "--timeout must be"),
                          (["--n", "0"], "--n must be >= 1")):
        assert mutants.main(["calc.py", "--tests", "test_calc.py", *argv]) == 2
        assert message in capsys.readouterr().err
    (repo / "broken.py").write_text("x = (\n")
    subprocess.run(["git", "add", "broken.py"], cwd=repo, check=True)
    subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "z"], cwd=repo, check=True)
    assert mutants.main(["broken.py", "--tests", "test_calc.py"]) == 2
    assert "broken.py: not Python" in capsys.readouterr().err


def test_an_interrupted_sweep_keeps_what_it_found_and_puts_the_file_back(repo, monkeypatch):
    monkeypatch.chdir(repo)
    real, calls = mutants._pytest, []

    def interrupted(tests, timeout):  # the baseline, one mutant, then Ctrl-C during the second
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(tests, timeout)

    monkeypatch.setattr(mutants, "_pytest", interrupted)
    with pytest.raises(KeyboardInterrupt):
        mutants.main(["calc.py", "--tests", "test_calc.py", "--all", "--json", "out.jsonl"])
    assert len((repo / "out.jsonl").read_text().splitlines()) == 1
    assert (repo / "calc.py").read_text() == MODULE
