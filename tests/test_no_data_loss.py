"""Never lose a user's data: --overwrite and --resume touch only what is provably skyscan's, and
every write is a temporary name renamed into place."""

from __future__ import annotations

import hashlib
import os
import stat
from pathlib import Path

import pytest

from skyscan.bench.cli import main
from skyscan.errors import DatasetExistsError
from skyscan.format import DatasetWriter, SequenceWriter, validate_dataset
from skyscan.format.atomic import write_text

from conftest import make_frames, make_info, write_dataset


def _tree(root: Path) -> dict[str, str]:
    """Every file under ``root`` -> sha256 of its bytes."""
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


def _semantic_kitti(root: Path) -> Path:
    """A SemanticKITTI-style tree: it has a ``sequences/`` folder, and is not ours."""
    for seq in ("00", "01"):
        d = root / "sequences" / seq
        (d / "velodyne").mkdir(parents=True)
        (d / "labels").mkdir()
        for i in range(3):
            (d / "velodyne" / f"{i:06d}.bin").write_bytes(os.urandom(64))
            (d / "labels" / f"{i:06d}.label").write_bytes(os.urandom(16))
        (d / "calib.txt").write_text("P0: 1 0 0 0\n")
        (d / "poses.txt").write_text("1 0 0 0 0 1 0 0 0 0 1 0\n")
    return root


@pytest.mark.parametrize("flag", ["--overwrite", "--resume", None])
def test_a_semantic_kitti_tree_is_never_deleted(tmp_path: Path, capsys, flag):
    root = _semantic_kitti(tmp_path / "kitti")
    before = _tree(root)
    argv = ["generate", "tiny", "--out", str(root), "--no-progress"] + ([flag] if flag else [])
    assert main(argv) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(root) in err[0]
    if flag == "--overwrite":
        assert "not a skyscan dataset folder" in err[0] and "SemanticKITTI" in err[0]
    assert _tree(root) == before
    assert sorted(p.name for p in root.iterdir()) == ["sequences"]  # no journal left behind


@pytest.mark.parametrize("manifest", ["format_version: banana\n", "name: someone else's\n", "- a list\n",
                                      "format_version: [1, 0]\n"])
def test_a_dataset_yaml_without_a_format_version_is_not_proof(tmp_path: Path, manifest: str):
    root = tmp_path / "other"
    (root / "sequences").mkdir(parents=True)
    (root / "sequences" / "a.mcap").write_bytes(b"theirs")
    (root / "dataset.yaml").write_text(manifest)
    before = _tree(root)
    with pytest.raises(DatasetExistsError, match="refusing to delete"):
        DatasetWriter(root, "0" * 64, mode="overwrite")
    assert _tree(root) == before


def test_overwrite_removes_only_the_files_the_old_dataset_lists(tmp_path: Path):
    root = write_dataset(tmp_path / "ds")
    (root / "README.md").write_text("my notes about this dataset")
    (root / "sequences" / "mine.txt").write_text("keep me")
    (root / "sequences" / "seq099.mcap").write_bytes(b"an mcap the manifest does not list")
    (root / "sequences" / ".seq000.mcap.4242.tmp").write_bytes(b"a torn write of ours")
    w = DatasetWriter(root, "1" * 64, mode="overwrite")
    assert not (root / "dataset.yaml").exists()
    assert sorted(p.name for p in (root / "sequences").iterdir()) == ["mine.txt", "seq099.mcap"]
    assert (root / "README.md").read_text() == "my notes about this dataset"
    assert (root / ".skyscan-journal.jsonl").read_text().startswith('{"config_sha256": "1111')
    with SequenceWriter(w.sequence_path("new"), make_info("new"), "{}\n", 0) as sw:
        sw.write(make_frames()[0])
    w.add(sw.record)
    w.finish(name="n", dataset_version="1", seed=0, preset="", config={}, order=["new"], splits={})
    report = validate_dataset(root)
    assert report.ok and len(report.warnings) == 2  # mine.txt and seq099.mcap: not listed, kept


def test_an_interrupted_overwrite_stays_provably_ours(tmp_path: Path, monkeypatch):
    """If --overwrite dies while deleting, the folder must still be recognised as skyscan's."""
    root = write_dataset(tmp_path / "ds")
    real_unlink = Path.unlink

    def dying_unlink(self, *a, **k):
        if self.suffix == ".mcap":
            raise KeyboardInterrupt  # the user pressed Ctrl-C part-way
        return real_unlink(self, *a, **k)

    monkeypatch.setattr(Path, "unlink", dying_unlink)
    with pytest.raises(KeyboardInterrupt):
        DatasetWriter(root, "1" * 64, mode="overwrite")
    monkeypatch.setattr(Path, "unlink", real_unlink)
    DatasetWriter(root, "1" * 64, mode="overwrite")  # still ours: overwrite goes through
    assert list((root / "sequences").iterdir()) == []


def test_resume_deletes_nothing_it_did_not_write(tmp_path: Path):
    root = tmp_path / "ds"
    w = DatasetWriter(root, "0" * 64)
    with SequenceWriter(w.sequence_path("seq000"), make_info("seq000"), "{}\n", 0) as sw:
        sw.write(make_frames()[0])
    w.add(sw.record)
    (root / "sequences" / "mine.txt").write_text("keep me")
    (root / "sequences" / "subdir").mkdir()
    (root / "sequences" / ".seq001.mcap.99.tmp").write_bytes(b"torn")
    w2 = DatasetWriter(root, "0" * 64, mode="resume")
    assert set(w2.completed) == {"seq000"}
    assert sorted(p.name for p in (root / "sequences").iterdir()) == ["mine.txt", "seq000.mcap", "subdir"]


def test_a_damaged_journal_line_is_one_error_saying_what_to_do(tmp_path: Path):
    """Only a torn last line (a crash mid-append) is dropped on its own. A damaged line in the
    middle is an error that says what to do; deleting it writes that sequence again."""
    from skyscan.errors import ManifestError

    root = tmp_path / "ds"
    w = DatasetWriter(root, "0" * 64)
    for sid in ("seq000", "seq001", "seq002"):
        with SequenceWriter(w.sequence_path(sid), make_info(sid), "{}\n", 0) as sw:
            sw.write(make_frames()[0])
        w.add(sw.record)
    journal = root / ".skyscan-journal.jsonl"
    lines = journal.read_text().splitlines()
    assert len(lines) == 4  # the config line, then one per sequence
    journal.write_text("\n".join(lines[:3] + [lines[3][:-9]]) + "\n")  # torn last line: dropped
    assert set(DatasetWriter(root, "0" * 64, mode="resume").completed) == {"seq000", "seq001"}
    journal.write_text("\n".join([lines[0], lines[1][:40] + "#" + lines[1][41:], *lines[2:]]) + "\n")
    with pytest.raises(ManifestError, match=r"jsonl: line 2 is not JSON; the journal is damaged: "
                                            r"delete that line to write its sequence again .* --overwrite"):
        DatasetWriter(root, "0" * 64, mode="resume")
    journal.write_text("\n".join([lines[0], *lines[2:]]) + "\n")  # the user deletes it
    assert set(DatasetWriter(root, "0" * 64, mode="resume").completed) == {"seq001", "seq002"}


def test_a_run_that_fails_before_any_sequence_leaves_no_folder(tmp_path: Path, capsys, monkeypatch):
    """A config the layout cannot place fails at its first sequence: nothing to resume, so nothing
    is left (before, an empty journalled folder that a rerun refused). A run that had finished
    sequences keeps them for --resume."""
    import skyscan.generators.dataset as gd

    cfg = tmp_path / "c.yaml"
    cfg.write_text("preset: tiny\nscene: {leaf_size_m: 1000000.0}\n")
    out = tmp_path / "out"
    argv = ["generate", str(cfg), "--out", str(out), "--no-progress", "--workers", "1"]
    assert main(argv) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "does not fit in a 50 m field" in err[0], err
    assert not out.exists()
    (tmp_path / "mine").mkdir()  # a folder the user made stays, empty
    assert main([*argv[:3], str(tmp_path / "mine"), *argv[4:]]) == 1
    assert list((tmp_path / "mine").iterdir()) == []

    real, calls = gd.write_job, []

    def second_fails(job):
        calls.append(job.sequence_id)
        if len(calls) == 2:
            raise OSError(28, "No space left on device")
        return real(job)

    monkeypatch.setattr(gd, "write_job", second_fails)
    assert main(["generate", "tiny", "--out", str(out), "--no-progress", "--workers", "1"]) == 1
    assert sorted(p.name for p in (out / "sequences").iterdir()) == [f"{calls[0]}.mcap"]
    monkeypatch.setattr(gd, "write_job", real)
    assert main(["generate", "tiny", "--out", str(out), "--no-progress", "--workers", "1", "--resume"]) == 0


def test_a_generate_worker_that_dies_is_one_line_and_resumable(tmp_path: Path, capsys, monkeypatch):
    """A pool worker killed mid-run (the out-of-memory killer) was BrokenProcessPool's traceback."""
    import signal

    import skyscan.generators.dataset as gd

    real = gd.write_job

    def dies_on_scene_7(job):  # runs in a forked pool worker
        if job.sequence_id == "scene-00007":
            os.kill(os.getpid(), signal.SIGKILL)
        return real(job)

    monkeypatch.setattr(gd, "write_job", dies_on_scene_7)
    out = tmp_path / "paper"
    cfg = tmp_path / "c.yaml"
    cfg.write_text("preset: paper\ngroups: [{name: scene, count: 40}]\n")
    assert main(["generate", str(cfg), "--out", str(out), "--no-progress", "--workers", "2"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].endswith(f"{out}: a worker process died (killed by the system, out of memory?); "
                                             "the sequences written so far are kept: rerun with --resume"), err
    monkeypatch.setattr(gd, "write_job", real)
    assert main(["generate", str(cfg), "--out", str(out), "--no-progress", "--workers", "2", "--resume"]) == 0
    assert validate_dataset(out).ok


def test_a_sequence_is_written_under_a_temporary_name_and_renamed(tmp_path: Path):
    """While a sequence is written, and after a crash, the file at its path is the old one."""
    path = tmp_path / "seq.mcap"
    path.write_bytes(b"the previous version")
    with SequenceWriter(path, make_info("seq"), "{}\n", 0) as w:
        for f in make_frames():
            w.write(f)
        assert path.read_bytes() == b"the previous version"
        assert [p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp")] == [w._tmp.name]
    assert path.read_bytes()[:8] == b"\x89MCAP0\r\n"
    with pytest.raises(RuntimeError):
        with SequenceWriter(path, make_info("seq"), "{}\n", 0) as w:
            w.write(make_frames()[0])
            raise RuntimeError("simulated crash")
    assert path.read_bytes()[:8] == b"\x89MCAP0\r\n" and len(list(tmp_path.iterdir())) == 1


def test_write_text_never_leaves_half_a_file(tmp_path: Path, monkeypatch):
    path = tmp_path / "dataset.yaml"
    path.write_text("old: true\n")

    def crash(*a, **k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", crash)
    with pytest.raises(OSError):
        write_text(path, "new: true\n" * 1000)
    assert path.read_text() == "old: true\n" and list(tmp_path.iterdir()) == [path]


def test_write_text_fsyncs_the_file_and_its_folder(tmp_path: Path, monkeypatch):
    synced = []
    real = os.fsync

    def spy(fd):
        synced.append(stat.S_ISDIR(os.fstat(fd).st_mode))
        real(fd)

    monkeypatch.setattr(os, "fsync", spy)
    write_text(tmp_path / "a.yaml", "a: 1\n")
    assert synced == [False, True]  # the file before the rename, the folder after it


def test_the_manifest_is_written_after_the_sequences_are_flushed(tmp_path: Path, monkeypatch):
    root = tmp_path / "ds"
    seen = []
    monkeypatch.setattr(os, "sync", lambda: seen.append((root / "dataset.yaml").exists()))
    write_dataset(root, n_sequences=1)
    assert seen == [False]


@pytest.mark.parametrize("mode", [[], ["--overwrite"], ["--resume"]], ids=["new", "overwrite", "resume"])
def test_a_folder_another_writer_holds_is_refused_untouched(tmp_path: Path, capsys, mode):
    """Two writers of one folder would delete or rename each other's files: while one holds it
    (here this test, as a running ``generate`` does), every mode is refused in one line and the
    folder is left as it was; once it is released, the same command writes the dataset."""
    from skyscan.format.dataset_writer import exclusive

    out = tmp_path / "data"
    if mode:
        assert main(["generate", "tiny", "--out", str(out), "--no-progress"]) == 0
    capsys.readouterr()
    before = _tree(out) if out.exists() else {}
    with exclusive(out):
        assert main(["generate", "tiny", "--out", str(out), "--no-progress", *mode]) == 1
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "another skyscan process is writing this dataset folder" in err[0], err
        assert _tree(out) == before
    assert main(["generate", "tiny", "--out", str(out), "--no-progress", *mode]) == 0
    assert validate_dataset(out).problems == []
