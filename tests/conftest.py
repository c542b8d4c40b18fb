"""Shared test helpers: small frames and datasets built by hand."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from skyscan.format import DatasetWriter, SequenceWriter
from skyscan.frame import Frame, ObjectLabel, Points, SequenceInfo
from skyscan.version import FORMAT_VERSION


def make_points(rng: np.random.Generator, n: int) -> Points:
    return Points(
        xyz=rng.normal(0, 10, (n, 3)).astype(np.float32),
        intensity=rng.random(n).astype(np.float32),
        ring=rng.integers(0, 64, n).astype(np.uint16),
        t_offset_ns=rng.integers(0, 100_000_000, n).astype(np.uint32),
        instance=rng.integers(0, 4, n).astype(np.uint32),
        class_id=rng.integers(0, 9, n).astype(np.uint8),
    )


def make_frames(seed: int = 0, n_frames: int = 3, n_points: int = 500) -> list[Frame]:
    """Deterministic hand-made frames. Frozen: tests/golden/v1 was written from them."""
    rng = np.random.default_rng(seed)
    frames = []
    for i in range(n_frames):
        pose = np.eye(4)
        pose[:3, 3] = [0.0, 0.0, 1.8]
        objects = (
            ObjectLabel(track_id=1, class_id=1, center=(10.0 + i, 2.0, 3.5), size=(0.6, 0.6, 0.2),
                        orientation=(0.0, 0.0, 0.3826834323650898, 0.9238795325112867),
                        velocity=(10.0, 0.0, 0.0), t_offset_ns=12_345, num_points=42, visible=True),
            ObjectLabel(track_id=2, class_id=2, center=(-5.0, 7.0, 2.0), size=(3.0, 3.0, 6.0),
                        orientation=(0.0, 0.0, 0.0, 1.0), velocity=(0.0, 0.0, 0.0),
                        t_offset_ns=50_000_000, num_points=0, visible=False),
        )
        frames.append(Frame(timestamp_ns=1_000_000_000 + i * 100_000_000, sensor_pose=pose,
                            points=make_points(rng, n_points), objects=objects))
    return frames


def make_info(sequence_id: str, format_version: str = FORMAT_VERSION) -> SequenceInfo:
    return SequenceInfo(sequence_id=sequence_id, format_version=format_version,
                        skyscan_version="0.1.0", generator="tests", preset="handmade", seed=7,
                        config_sha256="0" * 64, sensor="hdl64e")


def write_dataset(root: Path, n_sequences: int = 2, n_frames: int = 3, n_points: int = 500) -> Path:
    """A small valid dataset built from :func:`make_frames`."""
    w = DatasetWriter(root, config_sha256="0" * 64)
    ids = []
    for k in range(n_sequences):
        sid = f"seq{k:03d}"
        with SequenceWriter(w.sequence_path(sid), make_info(sid), "handmade: true\n",
                            box_lifetime_ns=150_000_000) as sw:
            for f in make_frames(seed=k, n_frames=n_frames, n_points=n_points):
                sw.write(f)
        w.add(sw.record)
        ids.append(sid)
    w.finish(name="handmade", dataset_version="1", seed=7, preset="handmade",
             config={"handmade": True}, order=ids, splits={"train": ids[:1], "test": ids[1:]})
    return root


@pytest.fixture
def dataset(tmp_path: Path) -> Path:
    return write_dataset(tmp_path / "ds")


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory) -> Path:
    """The ``tiny`` preset, generated once per session (a real dataset, a few seconds)."""
    from bench_helpers import generate_tiny

    return generate_tiny(tmp_path_factory.mktemp("tiny") / "tiny")


@pytest.fixture
def test_methods():
    """Register the bench tests' own methods (test-oracle, test-crashes, test-wrong-length)."""
    from bench_helpers import register_test_methods, unregister_test_methods

    register_test_methods()
    yield
    unregister_test_methods()


def resave_mcap(src: Path, dst: Path, *, encoding=None, drop=None, attachments: bool = False,
                **writer_kwargs) -> None:
    """Copy the MCAP file ``src`` to ``dst`` with the ``mcap`` package's writer (``writer_kwargs``):
    its schemas, its channels (message encoding ``encoding(channel)`` where given), its messages
    but those ``drop(channel, message, all_messages)`` is true for, its metadata, and its
    attachments with ``attachments``. Tests use it to make files skyscan did not write."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    with open(src, "rb") as f, open(dst, "wb") as out:
        reader = make_reader(f)
        summary = reader.get_summary()
        w = Writer(out, **writer_kwargs)
        w.start()
        for schema in summary.schemas.values():
            w.register_schema(schema.name, schema.encoding, schema.data)
        for ch in summary.channels.values():
            w.register_channel(ch.topic, encoding(ch) if encoding else ch.message_encoding, ch.schema_id)
        msgs = list(reader.iter_messages())
        for _, ch, m in msgs:
            if not (drop and drop(ch, m, msgs)):
                w.add_message(ch.id, m.log_time, m.data, m.publish_time)
        for meta in reader.iter_metadata():
            w.add_metadata(meta.name, meta.metadata)
        if attachments:
            for a in reader.iter_attachments():
                w.add_attachment(a.create_time, a.log_time, a.name, a.media_type, a.data)
        w.finish()
