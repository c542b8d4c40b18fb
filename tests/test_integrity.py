"""No silent corruption: chunk and summary CRCs, schemas of foreign files, every message decoded,
the manifest agreeing with its files and never pointing outside the dataset."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap.exceptions import McapError
from mcap.stream_reader import CRCValidationError, StreamReader
from mcap.writer import CompressionType, Writer

from skyscan.errors import CorruptFileError, FormatError, ManifestError, SchemaError
from skyscan.format import Dataset, SequenceReader, validate_dataset

from conftest import make_frames, resave_mcap, write_dataset


def _resave(src: Path, dst: Path, compression: str = "none", replace=None) -> None:
    """Copy a sequence file with the ``mcap`` writer (which records chunk and summary CRCs);
    ``replace(topic, index, data)`` may swap a message's bytes."""
    with open(src, "rb") as f, open(dst, "wb") as out:
        reader = make_reader(f)
        summary = reader.get_summary()
        w = Writer(out, compression=CompressionType[compression.upper()])
        w.start()
        for schema in summary.schemas.values():
            w.register_schema(schema.name, schema.encoding, schema.data)
        for ch in summary.channels.values():
            w.register_channel(ch.topic, ch.message_encoding, ch.schema_id)
        seen: dict[str, int] = {}
        for _, ch, m in reader.iter_messages():
            k = seen[ch.topic] = seen.get(ch.topic, -1) + 1
            data = replace(ch.topic, k, m.data) if replace else m.data
            w.add_message(ch.id, m.log_time, data, m.publish_time)
        for meta in reader.iter_metadata():
            w.add_metadata(meta.name, meta.metadata)
        for a in reader.iter_attachments():
            w.add_attachment(a.create_time, a.log_time, a.name, a.media_type, a.data)
        w.finish()


def _chunk_records_span(path: Path) -> list[tuple[int, int]]:
    """(offset, length) of each chunk's (compressed) records, from the mcap package's index."""
    spans = []
    with open(path, "rb") as f:
        for c in make_reader(f).get_summary().chunk_indexes:
            f.seek(c.chunk_start_offset + 9 + 8 + 8 + 8 + 4)
            (n,) = struct.unpack("<I", f.read(4))
            f.seek(n, 1)
            (length,) = struct.unpack("<Q", f.read(8))
            spans.append((f.tell(), length))
    return spans


def _flip(path: Path, offset: int) -> None:
    data = bytearray(path.read_bytes())
    data[offset] ^= 0x40
    path.write_bytes(bytes(data))


def _read_all(path: Path) -> list:
    with SequenceReader(path) as r:
        return list(r)


def test_a_flipped_byte_in_an_uncompressed_chunk_is_caught_naming_file_and_chunk(dataset: Path):
    path = dataset / "sequences" / "seq000.mcap"
    _resave(path, path.with_suffix(".tmp"))
    path.with_suffix(".tmp").replace(path)
    clean = _read_all(path)
    # a byte in the middle of the first frame's x coordinates: without a CRC it reads "fine"
    with open(path, "rb") as f:
        blob = f.read()
    x0 = clean[0].points.xyz[250].tobytes()
    at = blob.index(x0)
    _flip(path, at + 3)  # the exponent byte of a float32: metres become hundreds of metres
    with pytest.raises(CorruptFileError, match=r"seq000.mcap: chunk 1 of \d+ \(at byte \d+\): CRC mismatch"):
        _read_all(path)
    with open(path, "rb") as f:  # the mcap package, with its CRC check on, agrees it is corrupt
        with pytest.raises(CRCValidationError):
            list(make_reader(f, validate_crcs=True).iter_messages())
    report = validate_dataset(dataset)
    assert not report.ok and any("seq000.mcap: chunk 1" in p and "CRC mismatch" in p for p in report.problems)


@pytest.mark.parametrize("where", [0.1, 0.3, 0.5, 0.7, 0.9])
def test_a_flipped_byte_in_a_zstd_chunk_never_reads_as_data(dataset: Path, where: float):
    path = dataset / "sequences" / "seq000.mcap"
    clean = _read_all(path)
    (start, length), *_ = _chunk_records_span(path)
    _flip(path, start + int(where * length))
    try:
        got = _read_all(path)
    except FormatError as e:
        assert "seq000.mcap" in str(e)
        return
    # zstd happened to decode the same bytes: then every frame must be exactly the clean one
    assert all(a.points.equals(b.points) and a.objects == b.objects for a, b in zip(got, clean, strict=True))


def test_a_flipped_byte_in_the_summary_is_caught_on_opening(dataset: Path):
    path = dataset / "sequences" / "seq000.mcap"
    with open(path, "rb") as f:
        summary_start = make_reader(f).get_summary() and struct.unpack(
            "<Q", path.read_bytes()[-8 - 20:-8 - 12])[0]
    _flip(path, summary_start + 12)
    with pytest.raises(CorruptFileError, match="seq000.mcap: summary section: CRC mismatch"):
        SequenceReader(path)


def test_a_flipped_byte_in_the_config_attachment_is_caught(dataset: Path):
    path = dataset / "sequences" / "seq000.mcap"
    _flip(path, path.read_bytes().index(b"handmade: true") + 3)
    with SequenceReader(path) as r:
        with pytest.raises(CorruptFileError, match=r"seq000.mcap: attachment 'config.yaml' \(at byte \d+\): CRC"):
            r.config_yaml()
    report = validate_dataset(dataset)  # the data section's CRC, which covers it, says so first
    assert any("seq000.mcap: data section: CRC mismatch" in p for p in report.problems)


def test_a_flipped_byte_in_the_metadata_record_is_caught_by_validate(dataset: Path):
    """The metadata record sits outside every chunk: the data section's CRC covers it."""
    path = dataset / "sequences" / "seq000.mcap"
    with open(path, "rb") as f:  # the mcap package's reading of the DataEnd record: a CRC is there
        summary_start = struct.unpack("<Q", path.read_bytes()[-8 - 20:-8 - 12])[0]
        f.seek(summary_start - 4)
        assert struct.unpack("<I", f.read(4))[0] != 0
    _flip(path, path.read_bytes().index(b"handmade") + 1)  # the metadata's preset: still opens
    with SequenceReader(path) as r:
        assert r.info.preset != "handmade"
    report = validate_dataset(dataset)
    assert any("seq000.mcap: data section: CRC mismatch" in p for p in report.problems), report.problems


def test_a_flipped_byte_in_the_data_end_record_is_caught_by_validate(dataset: Path):
    """The DataEnd record's length sits after the bytes its CRC covers and before the summary's:
    no CRC sees it, yet a reader that walks the records (the mcap package's stream reader) is lost."""
    path = dataset / "sequences" / "seq000.mcap"
    data = path.read_bytes()
    summary_start = struct.unpack("<Q", data[-8 - 20:-8 - 12])[0]
    at = summary_start - 13  # opcode 0x0F, u64 length 4, u32 CRC
    assert data[at] == 0x0F and struct.unpack_from("<Q", data, at + 1)[0] == 4
    _flip(path, at + 1)
    with SequenceReader(path) as r:  # the frames themselves are intact
        assert len(list(r)) == 3
    with open(path, "rb") as f, pytest.raises(McapError):  # the mcap package's record walk is lost
        list(StreamReader(f).records)
    report = validate_dataset(dataset)
    assert any(f"seq000.mcap: corrupt MCAP data (the DataEnd record at byte {at} says it is 68 bytes "
               "long, not 4)" in p for p in report.problems), report.problems


def test_an_edited_config_in_the_manifest_is_caught_by_validate(dataset: Path):
    """dataset.yaml's copy of the resolved config is covered by no CRC; each file's config.yaml
    attachment is, so validate holds the one against the other."""
    manifest = dataset / "dataset.yaml"
    doc = yaml.safe_load(manifest.read_text())
    assert doc["config"] == {"handmade": True}
    assert validate_dataset(dataset).ok
    manifest.write_text(manifest.read_text().replace("handmade: true", "handmade: false", 1))
    assert yaml.safe_load(manifest.read_text())["config"] == {"handmade": False}
    report = validate_dataset(dataset)
    assert report.problems == [f"{manifest}: its config is not the config.yaml that 2 sequence file(s) "
                               "were written from (seq000.mcap, …); the manifest was edited or damaged"]


def _foreign(path: Path, schema=("sensor_msgs/msg/PointCloud2", "ros2msg"), message_encoding="cdr",
             topics=("/lidar/points", "/labels/boxes", "/labels/objects", "/tf")) -> None:
    """An MCAP with skyscan's topic names (and even its metadata record) but other schemas."""
    src = make_frames()[0]
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema(schema[0], schema[1], b"uint32 height\n")
        for topic in topics:
            ch = w.register_channel(topic, message_encoding, sid)
            w.add_message(ch, log_time=1, data=src.points.xyz.tobytes()[:400], publish_time=1)
        w.add_metadata("skyscan", {"format_version": "1.0.0", "sequence_id": "x", "skyscan_version": "0",
                                   "generator": "g", "preset": "", "seed": "0", "config_sha256": "0",
                                   "sensor": "hdl64e"})
        w.finish()


def test_a_ros2_bag_with_the_same_topic_names_is_refused_in_one_line(tmp_path: Path):
    path = tmp_path / "ros2.mcap"
    _foreign(path)
    with pytest.raises(SchemaError) as e:
        SequenceReader(path)
    msg = str(e.value)
    assert "\n" not in msg and "ros2.mcap: topic /lidar/points has schema 'sensor_msgs/msg/PointCloud2'" in msg
    assert "'cdr'" in msg and "'foxglove.PointCloud'" in msg


def test_the_right_schema_name_with_another_message_encoding_is_refused(tmp_path: Path, dataset: Path):
    src = dataset / "sequences" / "seq000.mcap"
    dst = tmp_path / "cbor.mcap"
    resave_mcap(src, dst, encoding=lambda ch: "cbor" if ch.topic == "/labels/objects" else ch.message_encoding,
                attachments=True)
    with pytest.raises(SchemaError, match=r"cbor.mcap: topic /labels/objects .* messages in 'cbor'"):
        SequenceReader(dst)


@pytest.mark.parametrize("topic, junk", [
    ("/labels/boxes", b"\xff\xff\xff\xff"),
    ("/tf", b"\x0a\xff\xff"),
    ("/labels/objects", b"not json"),
    ("/lidar/points", b"\x0a\x80"),
])
def test_validate_decodes_the_last_message_of_every_topic(dataset: Path, topic: str, junk: bytes):
    path = dataset / "sequences" / "seq001.mcap"
    tmp = path.with_suffix(".tmp")
    _resave(path, tmp, "zstd", replace=lambda t, k, d: junk if (t, k) == (topic, 2) else d)
    tmp.replace(path)
    report = validate_dataset(dataset)
    assert not report.ok
    assert any(f"seq001.mcap: {topic} message 3 at" in p and "does not decode" in p for p in report.problems)


def _edit_manifest(root: Path, edit) -> None:
    path = root / "dataset.yaml"
    doc = yaml.safe_load(path.read_text())
    edit(doc)
    path.write_text(yaml.safe_dump(doc, sort_keys=False))


def test_manifest_points_must_agree_with_the_file(dataset: Path):
    _edit_manifest(dataset, lambda d: d["sequences"][1].update(points=1499))
    report = validate_dataset(dataset)
    assert report.problems == [f"{dataset / 'sequences' / 'seq001.mcap'}: 1500 points on /lidar/points, "
                               "the manifest says 1499"]


def test_manifest_frames_must_agree_on_open_too(dataset: Path):
    _edit_manifest(dataset, lambda d: d["sequences"][0].update(frames=4))
    with pytest.raises(ManifestError, match="seq000.mcap: 3 frames, the manifest says 4"):
        list(Dataset(dataset).frames("seq000"))
    assert not validate_dataset(dataset).ok


@pytest.mark.parametrize("file", ["../outside.mcap", "/tmp/outside.mcap", "a/../../outside.mcap", "",
                                  "..\\outside.mcap"])
def test_manifest_files_stay_inside_the_dataset(dataset: Path, file: str):
    # a valid sequence file sits outside the dataset: the manifest must not be able to reach it
    outside = dataset / "outside.mcap"
    (dataset / "sequences" / "seq000.mcap").rename(outside)
    _edit_manifest(dataset, lambda d: d["sequences"][0].update(file=file))
    with pytest.raises(ManifestError, match=r"dataset.yaml: sequences\[0\].file .* must be a relative path "
                                            r"inside sequences/"):
        Dataset(dataset)
    report = validate_dataset(dataset)
    assert len(report.problems) == 1 and "sequences[0].file" in report.problems[0]


def test_crc_checks_leave_clean_files_reading_the_same(dataset: Path):
    """The checks must not change what a clean file reads as (the mcap package as the oracle)."""
    path = dataset / "sequences" / "seq000.mcap"
    with open(path, "rb") as f:
        ref = [m.data for _, c, m in make_reader(f, validate_crcs=True).iter_messages()
               if c.topic == "/lidar/points"]
    got = _read_all(path)
    for data, frame in zip(ref, got, strict=True):
        from foxglove_schemas_protobuf.PointCloud_pb2 import PointCloud

        msg = PointCloud()
        msg.ParseFromString(data)
        xyz = np.frombuffer(msg.data, np.float32).reshape(-1, 7)[:, :3]
        np.testing.assert_array_equal(xyz, frame.points.xyz)


def test_the_fast_crc_is_zlibs():
    """The reader's CRC-32 (ISA-L's where installed) gives zlib.crc32's values, chained too."""
    import zlib

    from skyscan.format.lean import crc32

    rng = np.random.default_rng(0)
    a, b = rng.bytes(100_003), rng.bytes(17)
    assert crc32(a) == zlib.crc32(a) and crc32(b, crc32(a)) == zlib.crc32(a + b) and crc32(b"") == 0


def test_the_bit_flip_sweep_finds_no_flip_that_reads_as_other_data(dataset: Path, tmp_path: Path, capsys):
    """`python -m skyscan.bench.bitflips` (the README's integrity figures), small: every flip of a
    sequence file fails reading or validate; every flip of a predictions file fails or reads the same."""
    from skyscan.bench import bitflips
    from skyscan.format.predictions import PredictionsInfo, PredictionsWriter

    from test_predictions import _result

    seq = dataset / "sequences" / "seq000.mcap"
    assert bitflips.main(["sequence", str(dataset), str(seq), "--flips", "60", "--seed", "3"]) == 0
    preds = tmp_path / "p.mcap"
    with PredictionsWriter(preds, PredictionsInfo("seq", "m")) as w:
        w.write(_result(100, 300, 0))
    assert bitflips.main(["predictions", str(preds), "--flips", "200", "--seed", "3"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith(f"60 single-bit flips of {seq} (") and out[0].endswith(" and 0 valid"), out
    assert out[1].endswith(" and 0 other data"), out


def _chunk_and_summary_crcs(path: Path) -> tuple[list[int], int]:
    from mcap.records import Chunk, Footer

    with open(path, "rb") as f:
        records = list(StreamReader(f, emit_chunks=True).records)
    return ([r.uncompressed_crc for r in records if isinstance(r, Chunk)],
            next(r.summary_crc for r in records if isinstance(r, Footer)))


def test_a_file_written_without_crcs_reads_and_verifies(dataset: Path, tmp_path: Path):
    """MCAP's CRCs are optional (0 = none written): a file from a writer that records none reads
    back the same frames and passes ``verify``; it is not mistaken for a corrupt one."""
    src = dataset / "sequences" / "seq000.mcap"
    dst = tmp_path / "nocrc.mcap"
    resave_mcap(src, dst, enable_crcs=False, attachments=True)
    chunk_crcs, summary_crc = _chunk_and_summary_crcs(dst)
    assert chunk_crcs and set(chunk_crcs) == {0} and summary_crc == 0
    assert all(c != 0 for c in _chunk_and_summary_crcs(src)[0])  # the original has them
    got, want = _read_all(dst), _read_all(src)
    assert len(got) == len(want) == 3
    assert all(a.points.equals(b.points) and a.objects == b.objects for a, b in zip(got, want, strict=True))
    with SequenceReader(dst) as r:
        counts, points = r.verify()
        assert r.config_yaml() == SequenceReader(src).config_yaml()
    assert counts["/lidar/points"] == 3 and points == sum(len(f.points) for f in want)


@pytest.mark.parametrize("offsets_start", ["past the end", "before the summary"])
def test_a_footer_pointing_outside_the_file_is_refused_without_a_crc(dataset: Path, tmp_path: Path,
                                                                      offsets_start: str):
    """Where no summary CRC was written, the footer's summary-offset pointer is checked by hand: one
    that points past the footer or before the summary is an unreadable file, not a summary cut at
    the wrong place."""
    path = tmp_path / "nocrc.mcap"
    resave_mcap(dataset / "sequences" / "seq000.mcap", path, enable_crcs=False)
    data = bytearray(path.read_bytes())
    summary_start, old = struct.unpack_from("<QQ", data, len(data) - 8 - 20)
    assert 0 < summary_start < old < len(data)
    new = len(data) + 100 if offsets_start == "past the end" else summary_start - 1
    struct.pack_into("<Q", data, len(data) - 8 - 12, new)
    path.write_bytes(bytes(data))
    with pytest.raises(FormatError, match=r"nocrc.mcap: unreadable MCAP \(footer points outside the file\)"):
        SequenceReader(path)


def _start_copy(reader, w: Writer):
    """Start ``w`` with the schemas and channels of ``reader``'s file; its summary."""
    summary = reader.get_summary()
    w.start()
    for schema in summary.schemas.values():
        w.register_schema(schema.name, schema.encoding, schema.data)
    for ch in summary.channels.values():
        w.register_channel(ch.topic, ch.message_encoding, ch.schema_id)
    return summary


def _write_frames_in_order(src: Path, dst: Path, order: list[int]) -> None:
    """``src``'s frames copied with the ``mcap`` writer in the order ``order`` (by frame index)."""
    with open(src, "rb") as f, open(dst, "wb") as out:
        reader = make_reader(f)
        w = Writer(out)
        summary = _start_copy(reader, w)
        msgs = list(reader.iter_messages())
        times = sorted({m.log_time for _, _, m in msgs})
        for k in order:
            for _, ch, m in msgs:
                if m.log_time == times[k]:
                    w.add_message(ch.id, m.log_time, m.data, m.publish_time)
        for meta in reader.iter_metadata():
            w.add_metadata(meta.name, meta.metadata)
        w.finish()


def test_verify_names_the_first_message_out_of_time_order(dataset: Path, tmp_path: Path):
    src = dataset / "sequences" / "seq000.mcap"
    path = tmp_path / "unordered.mcap"
    _write_frames_in_order(src, path, [0, 2, 1])
    with SequenceReader(path) as r:
        with pytest.raises(FormatError, match=r"unordered.mcap: /tf message 3 at 1100000000 ns is not after "
                                              r"the one before \(1200000000 ns\)"):
            r.verify()


def test_a_frame_at_time_zero_verifies(tmp_path: Path):
    """0 ns is a valid MCAP log time (a clock that starts at the first sweep, as an imported
    recording may): the first message is compared with nothing before it."""
    from skyscan.format import write_sequence
    from skyscan.frame import Frame, Points

    from conftest import make_info

    path = tmp_path / "zero.mcap"
    write_sequence(path, make_info("zero"), [Frame(0, np.eye(4), Points.empty(), ()),
                                             Frame(1, np.eye(4), Points.empty(), ())], "{}\n")
    with SequenceReader(path) as r:
        counts, points = r.verify()
        assert [f.timestamp_ns for f in r] == [0, 1]
    assert counts["/tf"] == 2 and points == 0


def test_an_unchunked_file_with_a_data_crc_is_checked_by_verify(dataset: Path, tmp_path: Path):
    """A file without chunks (another writer's) is read through the ``mcap`` package, which checks
    no CRC of loose messages; the data section's CRC, where the writer recorded one, is what covers
    them, and ``verify`` checks it as it does for skyscan's own files."""
    path = tmp_path / "unchunked.mcap"
    resave_mcap(dataset / "sequences" / "seq000.mcap", path, use_chunking=False, enable_data_crcs=True)
    with SequenceReader(path) as r:
        assert r.verify()[0]["/lidar/points"] == 3  # clean: it verifies
    with open(path, "rb") as f:
        points = next(m.data for _, ch, m in make_reader(f).iter_messages() if ch.topic == "/lidar/points")
    _flip(path, path.read_bytes().index(points[-56:]))  # the first cloud's next-to-last point's x
    assert len(_read_all(path)) == 3  # the frames still decode: nothing but the CRC can tell
    with SequenceReader(path) as r, pytest.raises(CorruptFileError, match="unchunked.mcap: data section: CRC mismatch"):
        r.verify()


def test_the_config_is_found_by_walking_a_file_without_an_attachment_index(dataset: Path, tmp_path: Path):
    """Without an attachment index the config.yaml attachment is found by name among the others."""
    from mcap.writer import IndexType

    src = dataset / "sequences" / "seq000.mcap"
    with open(src, "rb") as f:
        config = next(a.data for a in make_reader(f).iter_attachments() if a.name == "config.yaml")
    path = tmp_path / "walk.mcap"
    with open(src, "rb") as f, open(path, "wb") as out:
        reader = make_reader(f)
        w = Writer(out, index_types=IndexType.CHUNK | IndexType.METADATA, enable_data_crcs=True)  # no attachment index
        _start_copy(reader, w)
        for _, ch, m in reader.iter_messages():
            w.add_message(ch.id, m.log_time, m.data, m.publish_time)
        for meta in reader.iter_metadata():
            w.add_metadata(meta.name, meta.metadata)
        w.add_attachment(0, 0, "notes.txt", "text/plain", b"not the config")
        w.add_attachment(0, 0, "config.yaml", "application/yaml", config)
        w.finish()
    with open(path, "rb") as f:
        assert not make_reader(f).get_summary().attachment_indexes
    with SequenceReader(path) as r:
        assert r.config_yaml() == config.decode()
    good = path.read_bytes()
    _flip(path, good.index(config[:20]) + 5)  # the data section's CRC covers it
    with SequenceReader(path) as r, pytest.raises(CorruptFileError, match="walk.mcap: .*crc"):
        r.config_yaml()
    path.write_bytes(good)
    _flip(path, good.index(b"\x28\xb5\x2f\xfd"))  # a chunk's zstd frame, which the walk decompresses
    with SequenceReader(path) as r, pytest.raises(FormatError, match="walk.mcap: config.yaml attachment unreadable"):
        r.config_yaml()


def test_a_required_topic_on_two_channels_is_refused(dataset: Path, tmp_path: Path):
    src = dataset / "sequences" / "seq000.mcap"
    path = tmp_path / "twice.mcap"
    with open(src, "rb") as f, open(path, "wb") as out:
        reader = make_reader(f)
        w = Writer(out)
        summary = _start_copy(reader, w)
        points = next(c for c in summary.channels.values() if c.topic == "/lidar/points")
        w.register_channel(points.topic, points.message_encoding, points.schema_id)
        for _, ch, m in reader.iter_messages():
            w.add_message(ch.id, m.log_time, m.data, m.publish_time)
        for meta in reader.iter_metadata():
            w.add_metadata(meta.name, meta.metadata)
        w.finish()
    with pytest.raises(SchemaError, match="twice.mcap: topic /lidar/points is on two channels"):
        SequenceReader(path)


def test_verify_refuses_two_messages_of_a_topic_at_one_time(dataset: Path, tmp_path: Path):
    path = tmp_path / "again.mcap"
    _write_frames_in_order(dataset / "sequences" / "seq000.mcap", path, [0, 1, 1])
    with SequenceReader(path) as r:
        with pytest.raises(FormatError, match=r"again.mcap: /tf message 3 at 1100000000 ns is not after "
                                              r"the one before \(1100000000 ns\)"):
            r.verify()


def test_an_edited_config_names_its_one_file_without_an_ellipsis(tmp_path: Path):
    root = write_dataset(tmp_path / "one", n_sequences=1, n_frames=2)
    report = validate_dataset(root)
    assert report.ok and (report.sequences, report.frames) == (1, 2)
    manifest = root / "dataset.yaml"
    manifest.write_text(manifest.read_text().replace("handmade: true", "handmade: false", 1))
    assert validate_dataset(root).problems == [
        f"{manifest}: its config is not the config.yaml that 1 sequence file(s) were written from "
        "(seq000.mcap); the manifest was edited or damaged"]
