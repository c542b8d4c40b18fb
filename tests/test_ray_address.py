"""A Ray address is checked before any work: Ray's own connect retries for minutes, printing
warnings, while the output folder already exists."""

from __future__ import annotations

import socket

import pytest

from skyscan.bench.cli import main
from skyscan.bench.executors import ExecutorError, check_reachable


def _closed_port() -> int:
    with socket.socket() as s:  # bound, then closed: nothing listens there afterwards
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_listening_address_passes_and_a_closed_one_is_refused():
    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen()
        port = server.getsockname()[1]
        check_reachable(f"127.0.0.1:{port}")
        check_reachable(f"ray://127.0.0.1:{port}")
    with pytest.raises(ExecutorError, match="cannot reach Ray at 127.0.0.1:.*refused"):
        check_reachable(f"127.0.0.1:{_closed_port()}")
    for bad in ("nohost", "nohost:", ":6379", "host:port"):
        with pytest.raises(ExecutorError, match="expected HOST:PORT"):
            check_reachable(bad)


@pytest.mark.parametrize("command", [["generate", "tiny", "--out", "OUT"], ["bench", "quick", "--out", "OUT"]])
def test_an_unreachable_address_is_one_line_and_makes_no_folder(tmp_path, capsys, command):
    out = tmp_path / "out"
    argv = [str(out) if a == "OUT" else a for a in command]
    assert main([*argv, "--executor", "ray", "--address", f"127.0.0.1:{_closed_port()}"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cannot reach Ray at 127.0.0.1:" in err[0], err
    assert not out.exists()
