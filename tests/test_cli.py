"""The CLI: one clear line on stderr and a non-zero exit for every error."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from skyscan.bench.cli import main


def test_info_prints_counts(dataset: Path, capsys):
    assert main(["info", str(dataset)]) == 0
    out = capsys.readouterr().out
    assert "sequences 2 (train 1, test 1)" in out and "frames    6" in out
    assert "points    3000" in out
    # two tracks per sequence: one drone (visible), one tree (not)
    assert main(["info", str(dataset), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["classes"]["drone"] == {"labels": 6, "tracks": 2, "visible": 6, "scanned": 6, "points": 42 * 6,
                                     "scanned_fraction": 1.0}
    assert s["classes"]["tree"] == {"labels": 6, "tracks": 2, "visible": 0, "scanned": 0, "points": 0,
                                    "scanned_fraction": 0.0}
    assert "100.0%" in out_table(dataset, capsys) and " 0.0%" in out_table(dataset, capsys)
    assert main(["info", str(dataset), "--json", "--min-points", "43"]) == 0
    assert json.loads(capsys.readouterr().out)["classes"]["drone"]["scanned"] == 0


def out_table(dataset: Path, capsys) -> str:
    assert main(["info", str(dataset)]) == 0
    return capsys.readouterr().out


def test_validate_ok_and_bad(dataset: Path, capsys):
    assert main(["validate", str(dataset), "--checksums"]) == 0
    assert "valid (2 sequences, 6 frames, checksums verified)" in capsys.readouterr().out
    (dataset / "sequences" / "seq001.mcap").write_bytes(b"junk")
    assert main(["validate", str(dataset)]) == 1
    err = capsys.readouterr().err
    assert "seq001.mcap: not an MCAP file" in err and "INVALID" in err


def test_error_is_one_line_and_verbose_adds_traceback(tmp_path: Path):
    cmd = [sys.executable, "-m", "skyscan.bench.cli", "info", str(tmp_path / "nothing")]
    out = subprocess.run(cmd, capture_output=True, text=True)
    assert out.returncode == 1
    assert out.stderr.strip().splitlines() == [f"skyscan info: error: {tmp_path / 'nothing'}: no such "
                                               "dataset folder"]
    out = subprocess.run(cmd + ["--verbose"], capture_output=True, text=True)
    assert out.returncode == 1 and "Traceback" in out.stderr


def test_methods_lists_without_error(capsys):
    assert main(["methods"]) == 0


@pytest.mark.parametrize("text, value", [
    ("3", 3), ("012", 12), ("-0", 0), ("1_000", 1000), ("0.5", 0.5), (".5", 0.5), ("1e-3", 0.001),
    ("2E3", 2000.0), ("inf", float("inf")), ("true", True), ("False", False), ("", None), ("null", None),
    ("yes", "yes"), ("on", "on"), ("abc", "abc"), (" 7 ", 7), ("[1e-3, 2]", [0.001, 2]),
    ('{"min_steps": 0}', {"min_steps": 0}), ("{a: 1}", {"a": 1}), ("[cube, sphere]", ["cube", "sphere"]),
])
def test_a_command_line_value_reads_as_written(text, value):
    """--param and --set values (YAML alone read 1e-3 as a string, 012 as 10, yes as true)."""
    from skyscan.bench.checks import parse_value

    got = parse_value(text, "--param")
    assert got == value and type(got) is type(value)


def test_version_names_the_format_and_the_numeric_platform(capsys):
    from skyscan.bench.numerics import numeric_platform
    from skyscan.version import FORMAT_VERSION, __version__

    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0
    assert capsys.readouterr().out == (f"skyscan {__version__} (dataset format {FORMAT_VERSION}; "
                                       f"numeric platform {numeric_platform()})\n")
