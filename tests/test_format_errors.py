"""Bad input: each gives one clear error naming the file and the problem."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from mcap.writer import Writer

from skyscan.errors import ChecksumError, FormatVersionError, ManifestError, MissingTopicError, \
    NotMcapError, TruncatedFileError
from skyscan.format import Dataset, SequenceReader, SequenceWriter, validate_dataset, write_sequence
from skyscan.version import FORMAT_VERSION

from conftest import make_frames, make_info, write_dataset


def test_truncated_file_is_reported_as_truncated(dataset: Path):
    path = dataset / "sequences" / "seq000.mcap"
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(TruncatedFileError, match="seq000.mcap: truncated"):
        SequenceReader(path)
    report = validate_dataset(dataset)
    assert not report.ok and any("truncated" in p and "seq000.mcap" in p for p in report.problems)


def test_crash_mid_write_leaves_no_file(tmp_path: Path):
    path = tmp_path / "crash.mcap"
    with pytest.raises(RuntimeError):
        with SequenceWriter(path, make_info("crash"), "{}\n", 0) as w:
            w.write(make_frames()[0])
            raise RuntimeError("simulated crash")
    assert list(tmp_path.iterdir()) == []


def test_crash_before_manifest_is_not_a_valid_dataset(tmp_path: Path):
    from skyscan.format import DatasetWriter

    root = tmp_path / "ds"
    w = DatasetWriter(root, config_sha256="0" * 64)
    with SequenceWriter(w.sequence_path("seq000"), make_info("seq000"), "{}\n", 0) as sw:
        sw.write(make_frames()[0])
    w.add(sw.record)
    # the process dies here, before finish()
    report = validate_dataset(root)
    assert not report.ok and "dataset.yaml: missing" in report.problems[0]
    with pytest.raises(ManifestError, match="not a complete skyscan dataset"):
        Dataset(root)


def test_not_mcap(tmp_path: Path):
    path = tmp_path / "notes.mcap"
    path.write_text("these are not the points you are looking for\n")
    with pytest.raises(NotMcapError, match="notes.mcap: not an MCAP file"):
        SequenceReader(path)


def test_newer_major_format_in_manifest(dataset: Path):
    path = dataset / "dataset.yaml"
    doc = yaml.safe_load(path.read_text())
    doc["format_version"] = "2.0.0"
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(FormatVersionError) as e:
        Dataset(dataset)
    assert "2.0.0" in str(e.value) and FORMAT_VERSION in str(e.value) and "dataset.yaml" in str(e.value)
    assert not validate_dataset(dataset).ok


def test_newer_major_format_in_file(tmp_path: Path):
    path = tmp_path / "future.mcap"
    write_sequence(path, make_info("future", format_version="2.1.0"), make_frames()[:1], "{}\n")
    with pytest.raises(FormatVersionError, match=rf"future.mcap: format_version 2.1.0 .* {FORMAT_VERSION}"):
        SequenceReader(path)


def test_same_major_newer_minor_reads(tmp_path: Path):
    path = tmp_path / "minor.mcap"
    write_sequence(path, make_info("minor", format_version="1.7.0"), make_frames()[:1], "{}\n")
    assert len(list(SequenceReader(path))) == 1


def test_missing_required_topic(tmp_path: Path):
    path = tmp_path / "partial.mcap"
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema("skyscan.ObjectLabels", "jsonschema", b"{}")
        ch = w.register_channel("/labels/objects", "json", sid)
        w.add_message(ch, log_time=1, data=b'{"objects": []}', publish_time=1)
        w.finish()
    with pytest.raises(MissingTopicError, match=r"partial.mcap: missing required topic\(s\) /lidar/points"):
        SequenceReader(path)


def test_checksum_mismatch(dataset: Path):
    # replace a file with another valid sequence of the same id: structure is fine, bytes differ
    path = dataset / "sequences" / "seq001.mcap"
    write_sequence(path, make_info("seq001"), make_frames(seed=99), "handmade: true\n")
    assert validate_dataset(dataset).ok
    report = validate_dataset(dataset, checksums=True)
    assert not report.ok and "seq001.mcap: sha256" in report.problems[0]
    with pytest.raises(ChecksumError, match="seq001.mcap"):
        Dataset(dataset).verify_checksums()


def test_manifest_names_missing_file(dataset: Path):
    (dataset / "sequences" / "seq000.mcap").unlink()
    report = validate_dataset(dataset)
    assert report.problems == [f"{dataset / 'dataset.yaml'}: names sequences/seq000.mcap, "
                               "which does not exist"]
    with pytest.raises(ManifestError, match="seq000.mcap, which does not exist"):
        Dataset(dataset).open("seq000")


def test_frame_count_disagreeing_with_manifest(tmp_path: Path):
    root = write_dataset(tmp_path / "ds", n_sequences=1)
    write_sequence(root / "sequences" / "seq000.mcap", make_info("seq000"), make_frames(n_frames=2),
                   "{}\n")
    report = validate_dataset(root)
    assert any("2 frames, the manifest says 3" in p for p in report.problems)


def test_stray_temporary_file_is_a_warning_not_a_problem(dataset: Path):
    (dataset / "sequences" / ".seq002.mcap.123.tmp").write_bytes(b"\x89MCAP0\r\n half")
    report = validate_dataset(dataset)
    assert report.ok and len(report.warnings) == 1
