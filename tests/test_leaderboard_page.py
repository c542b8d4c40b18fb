"""index.html in a real headless browser (Debian's chromium; .ci/run installs it when missing)."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from skyscan.bench.jobs import run_suite
from skyscan.bench.leaderboard import write_leaderboard
from skyscan.bench.suites import load_suite

from test_bench import write_suite

# the flags known to work here: no sandbox as root, no GPU, and no background networking (the
# machine's closed network refuses it)
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--enable-logging=stderr", "--v=0"]


def chromium() -> str:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is missing; .ci/run installs Debian's chromium")
        pytest.skip("chromium is not installed (apt-get install chromium)")
    return exe


def render(page: Path, profile: Path) -> tuple[str, list[str]]:
    out = subprocess.run([chromium(), *FLAGS, f"--user-data-dir={profile}", "--dump-dom", page.as_uri()],
                         capture_output=True, text=True, timeout=120)
    console = [line for line in out.stderr.splitlines() if ":CONSOLE" in line]
    return out.stdout, console


@pytest.fixture(scope="module")
def page(tmp_path_factory, tiny_dataset) -> Path:
    root = tmp_path_factory.mktemp("page")
    from bench_helpers import register_test_methods, unregister_test_methods

    register_test_methods()
    try:
        data = root / "data" / "tiny-v1-s0"
        shutil.copytree(tiny_dataset, data)
        suite = load_suite(write_suite(root / "suite"), allow_unfrozen=True)
        run_suite(suite, root / "results", only=["test-oracle", "grid-gauss", "test-crashes"], workers=1,
                  data_dir=root / "data", log=lambda s: None)
    finally:
        unregister_test_methods()
    write_leaderboard(root / "results", root / "lb")
    return root / "lb" / "index.html"


def test_page_loads_without_console_errors_and_shows_the_tables(page: Path, tmp_path: Path):
    dom, console = render(page, tmp_path / "profile")
    assert console == []
    assert 'data-ready="1"' in dom  # the script ran to its end
    tables = re.findall(r'<table class="leaderboard" data-task="(\w+)">', dom)
    assert tables == ["main", "shuf"]
    rows = re.findall(r'<tr data-method="([\w-]+)">', dom)
    assert rows[:3] == ["test-oracle", "grid-gauss", "test-crashes"]  # ranked; no coverage: by name
    assert len(rows) == 6
    assert "coverage ↑" in dom and "1 failed" in dom
    assert dom.count('class="track"') == 1  # the oracle's tracks; the detectors have none
    assert 'class="timing"' in dom


def test_a_broken_page_is_caught(page: Path, tmp_path: Path):
    broken = tmp_path / "broken.html"
    broken.write_text(page.read_text().replace("render();\n</script>", "render(); notDefined();\n</script>"))
    _, console = render(broken, tmp_path / "profile")
    assert any("notDefined is not defined" in line for line in console)


def test_page_data_is_results_json(page: Path):
    html = page.read_text()
    blob = re.search(r'<script type="application/json" id="data">(.*?)</script>', html, re.S).group(1)
    embedded = json.loads(blob.replace("<\\/", "</"))["results"]
    assert embedded == json.loads((page.parent / "results.json").read_text())
