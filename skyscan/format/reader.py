"""Read sequence files and dataset folders, streaming one frame at a time."""

from __future__ import annotations

import io
import os
import struct
from collections.abc import Iterator
from pathlib import Path
from typing import BinaryIO

from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from google.protobuf.message import DecodeError
from mcap.exceptions import McapError
from mcap.reader import SeekingReader
from mcap.records import Attachment
from mcap.stream_reader import CRCValidationError, StreamReader
from zstandard import ZstdError

from ..errors import ChecksumError, CorruptFileError, FormatError, ManifestError, MissingTopicError, \
    NotMcapError, SchemaError, TruncatedFileError
from ..frame import Frame, ObjectLabel, SequenceInfo
from . import codec
from .atomic import checksum_problem
from .chunks import detach, iter_chunks
from .lean import MAGIC, ChunkError, CrcError, LeanSummary, check_data_section, read_attachment, \
    read_metadata, read_summary
from .manifest import SEQUENCES_DIR, Manifest, check_format_version, load_manifest, missing_sequence
from .topics import (
    BOXES_TOPIC,
    CONFIG_ATTACHMENT,
    METADATA_NAME,
    OBJECTS_TOPIC,
    POINTS_TOPIC,
    REQUIRED_TOPICS,
    TF_TOPIC,
    TOPIC_SCHEMAS,
)

_FRAME_TOPICS = (TF_TOPIC, POINTS_TOPIC, OBJECTS_TOPIC)
_UNDECODABLE = (ValueError, KeyError, TypeError, DecodeError)


def _decode_boxes(data: bytes) -> SceneUpdate:
    msg = SceneUpdate()
    msg.ParseFromString(bytes(data))
    return msg


#: How :meth:`SequenceReader.verify` decodes each topic.
_DECODERS = {POINTS_TOPIC: codec.decode_points, TF_TOPIC: codec.decode_tf,
             OBJECTS_TOPIC: codec.decode_objects, BOXES_TOPIC: _decode_boxes}


def check_container(path: Path) -> None:
    """Tell a foreign file from a truncated one by the MCAP magic at both ends."""
    path = Path(path)
    try:
        size = path.stat().st_size
        with open(path, "rb") as f:
            head = f.read(len(MAGIC))
            f.seek(max(0, size - len(MAGIC)))
            tail = f.read(len(MAGIC))
    except FileNotFoundError:
        raise FormatError(f"{path}: no such file") from None
    if head != MAGIC:
        raise NotMcapError(f"{path}: not an MCAP file (it does not start with the MCAP magic)")
    if size < 2 * len(MAGIC) or tail != MAGIC:
        raise TruncatedFileError(f"{path}: truncated MCAP file ({size} bytes, no closing magic); "
                                 "it was cut short while being written or copied")


#: (schemas, channels, message encodings) of the last summary whose topics passed
#: :meth:`SequenceReader._check_topics`, and its result: the files of a dataset share them.
_CHECKED_TOPICS: tuple[tuple[dict, dict, dict], dict[str, int]] | None = None

#: Files up to this size (bytes) are read whole at opening, in one system call, and parsed from
#: memory: a one-frame file then costs one read instead of one per record (footer, summary,
#: metadata, chunk); larger files are read a record or a chunk at a time, as they are needed.
SMALL_FILE = 1 << 20


def _open(path: Path) -> BinaryIO:
    """``path`` open for reading: its bytes in memory if it is at most :data:`SMALL_FILE` long,
    else the file itself (buffered)."""
    try:
        raw = open(path, "rb", buffering=0)
    except FileNotFoundError:
        raise FormatError(f"{path}: no such file") from None
    try:
        size = os.fstat(raw.fileno()).st_size
        if size > SMALL_FILE:
            return io.BufferedReader(raw)
        chunks = []
        while size > 0:  # a regular file returns it all in one read; a short read asks again
            chunk = raw.read(size)
            if not chunk:
                break
            chunks.append(chunk)
            size -= len(chunk)
        raw.close()
        return io.BytesIO(chunks[0] if len(chunks) == 1 else b"".join(chunks))
    except BaseException:
        raw.close()
        raise


class SequenceReader:
    """One sequence file of format v1.

    Opening checks the container, the summary's CRC, the ``skyscan`` metadata record, its format
    version, and that every required topic is there with format v1's schema name, schema encoding
    and message encoding (:data:`~.topics.TOPIC_SCHEMAS`); frames are then read lazily, a chunk at a
    time, each chunk's CRC checked before any of its messages is decoded.

    Attributes
    ----------
    path : Path
    info : SequenceInfo
    num_frames : int
        From the file's statistics (messages on ``/lidar/points``).
    topic_counts : dict of str to int
        Messages per topic.
    """

    def __init__(self, path: Path):
        self.path = path if isinstance(path, Path) else Path(path)
        self._file = _open(self.path)
        try:
            if self._file.read(len(MAGIC)) != MAGIC:
                raise NotMcapError(f"{self.path}: not an MCAP file (it does not start with the MCAP magic)")
            summary = read_summary(self._file)
            if summary is None or not summary.chunks:
                summary = self._summary_from_mcap(summary.summary_start if summary else 0)
            self._summary = summary
            topics = self._check_topics(summary)
            if METADATA_NAME not in summary.metadata:
                raise FormatError(f"{self.path}: no '{METADATA_NAME}' metadata record")
            _, m = read_metadata(self._file, *summary.metadata[METADATA_NAME])
            check_format_version(m.get("format_version", "?"), str(self.path))
            self.info = self._info(m)
            counts = summary.message_counts
            self.num_frames = int(counts.get(topics[POINTS_TOPIC], 0))
            self.topic_counts = {t: int(counts.get(cid, 0)) for t, cid in topics.items()}
            self._frame_channels = {topics[t]: t for t in _FRAME_TOPICS}
            self._topic_channels = {topics[t]: t for t in REQUIRED_TOPICS}
        except CrcError as e:
            self._file.close()
            raise CorruptFileError(f"{self.path}: {e}") from None
        except (McapError, ChunkError, struct.error, UnicodeDecodeError, ValueError) as e:
            self._file.close()
            check_container(self.path)  # a foreign or truncated file says so
            raise FormatError(f"{self.path}: unreadable MCAP ({e})") from None
        except Exception:
            self._file.close()
            raise

    def _check_topics(self, summary: LeanSummary) -> dict[str, int]:
        """Channel id of each required topic, each checked against format v1's schema."""
        global _CHECKED_TOPICS
        layout = (summary.schemas, summary.channels, summary.message_encodings)
        if _CHECKED_TOPICS is not None and _CHECKED_TOPICS[0] == layout:
            return dict(_CHECKED_TOPICS[1])
        topics: dict[str, int] = {}
        for cid, (topic, _) in summary.channels.items():
            if topic in TOPIC_SCHEMAS and topic in topics:
                raise SchemaError(f"{self.path}: topic {topic} is on two channels; format v1 has one")
            topics[topic] = cid
        missing = [t for t in REQUIRED_TOPICS if t not in topics]
        if missing:
            from .predictions import DETECTIONS_TOPIC  # here only: predictions imports this module

            if DETECTIONS_TOPIC in topics:
                raise MissingTopicError(
                    f"{self.path}: a skyscan predictions file (a run's output), not a sequence file; "
                    "read it with skyscan.format.predictions.read_predictions, or see it over its "
                    "dataset with 'skyscan view DATASET --run RUN'")
            raise MissingTopicError(f"{self.path}: missing required topic(s) {', '.join(missing)}")
        for topic in REQUIRED_TOPICS:
            cid = topics[topic]
            name, encoding = summary.schemas.get(summary.channels[cid][1], ("", ""))
            got = (name, encoding, summary.message_encodings.get(cid, ""))
            want = TOPIC_SCHEMAS[topic]
            if got != want:
                raise SchemaError(
                    f"{self.path}: topic {topic} has schema {got[0] or 'none'!r} ({got[1] or 'no'} "
                    f"encoding), messages in {got[2]!r}; format v1 has {want[0]!r} ({want[1]}), "
                    f"messages in {want[2]!r}: not a skyscan sequence file")
        _CHECKED_TOPICS = ((dict(summary.schemas), dict(summary.channels),
                            dict(summary.message_encodings)), dict(topics))
        return topics

    def _info(self, m: dict[str, str]) -> SequenceInfo:
        """The ``skyscan`` metadata record as a :class:`SequenceInfo`, every key checked."""
        keys = ("sequence_id", "format_version", "skyscan_version", "generator", "preset", "seed",
                "config_sha256", "sensor")
        lacking = [k for k in keys if k not in m]
        if lacking:
            raise FormatError(f"{self.path}: metadata record '{METADATA_NAME}' lacks "
                              f"{', '.join(map(repr, lacking))}")
        try:
            seed = int(m["seed"])
        except ValueError:
            raise FormatError(f"{self.path}: metadata seed {m['seed']!r} is not an integer") from None
        return SequenceInfo(
            sequence_id=m["sequence_id"], format_version=m["format_version"],
            skyscan_version=m["skyscan_version"], generator=m["generator"], preset=m["preset"],
            seed=seed, config_sha256=m["config_sha256"], sensor=m["sensor"])

    def _summary_from_mcap(self, summary_start: int = 0) -> LeanSummary:
        """The summary through the ``mcap`` package (files written without chunk indexes);
        ``summary_start`` as the footer gives it (0 if unknown), for :meth:`verify`'s check of the
        data section's CRC."""
        summary = self._mcap().get_summary()
        if summary is None:
            raise TruncatedFileError(f"{self.path}: MCAP file has no summary section")
        stats = summary.statistics
        return LeanSummary(
            schemas={i: (s.name, s.encoding) for i, s in summary.schemas.items()},
            channels={i: (c.topic, c.schema_id) for i, c in summary.channels.items()},
            message_encodings={i: c.message_encoding for i, c in summary.channels.items()},
            message_counts=dict(stats.channel_message_counts) if stats else {},
            chunks=sorted((c.chunk_start_offset, c.chunk_length) for c in summary.chunk_indexes),
            metadata={m.name: (m.offset, m.length) for m in summary.metadata_indexes},
            attachments={a.name: (a.offset, a.length) for a in summary.attachment_indexes},
            summary_start=summary_start,
        )

    def _mcap(self) -> SeekingReader:
        """The ``mcap`` package's reader over this file (it starts by checking the magic), with its
        CRC checks on."""
        self._file.seek(0)
        return SeekingReader(self._file, validate_crcs=True)

    def close(self) -> None:
        self._file.close()

    def __enter__(self) -> "SequenceReader":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def config_yaml(self) -> str:
        """The resolved config attached to the file (its CRC checked; without an attachment index,
        the data section's, where the writer recorded one)."""
        try:
            if CONFIG_ATTACHMENT in self._summary.attachments:
                _, data = read_attachment(self._file, *self._summary.attachments[CONFIG_ATTACHMENT])
                return data.decode()
            # no attachment index: walk every record (the mcap package's seeking reader finds no
            # attachment without one), to the end, so that the data section's CRC is checked
            found = None
            self._file.seek(0)
            for record in StreamReader(self._file, validate_crcs=True).records:
                if found is None and isinstance(record, Attachment) and record.name == CONFIG_ATTACHMENT:
                    found = record.data
            if found is not None:
                return found.decode()
        except (CrcError, CRCValidationError) as e:
            raise CorruptFileError(f"{self.path}: {e}") from None
        except (ChunkError, McapError, struct.error, UnicodeDecodeError, ZstdError, RuntimeError, OverflowError,
                MemoryError) as e:  # the last four from the walk's decompression of a damaged chunk
            raise FormatError(f"{self.path}: {CONFIG_ATTACHMENT} attachment unreadable ({e})") from None
        raise FormatError(f"{self.path}: no {CONFIG_ATTACHMENT} attachment")

    def _iter_chunks(self, channels: dict[int, str]) -> Iterator[list[tuple[str, int, memoryview]]]:
        """(topic, log time, data) of the messages on ``channels``, a list per chunk; a chunk's
        views are valid only until the next list is asked for (see :func:`.chunks.iter_chunks`)."""
        try:
            if not self._summary.chunks:  # an unchunked file: the mcap package's linear walk
                for _, channel, message in self._mcap().iter_messages(log_time_order=False):
                    if channel.id in channels:
                        yield [(channels[channel.id], message.log_time, memoryview(message.data))]
                return
            for messages in iter_chunks(self._file, self._summary.chunks, set(channels)):
                yield [(channels[cid], t, data) for cid, t, data in messages]
        except (CrcError, CRCValidationError) as e:
            raise CorruptFileError(f"{self.path}: {e}") from None
        except (ChunkError, McapError, struct.error, RuntimeError) as e:
            raise FormatError(f"{self.path}: corrupt MCAP data ({e})") from None

    def _iter_messages(self, channels: dict[int, str]) -> Iterator[tuple[str, int, memoryview]]:
        """(topic, log time, data) of the messages on ``channels``; each view is valid only until
        the next message is asked for (decode it at once)."""
        for messages in self._iter_chunks(channels):
            yield from messages

    def __iter__(self) -> Iterator[Frame]:
        """Frames in time order, decoded one at a time (the writer only appends later frames,
        so file order is time order)."""
        current: dict[str, memoryview | bytes] = {}
        t_current = None
        for messages in self._iter_chunks(self._frame_channels):
            for topic, t, data in messages:
                if t_current is not None and t != t_current:
                    yield self._frame(t_current, current)
                    current = {}
                t_current = t
                current[topic] = data
            # a frame that goes on in the next chunk keeps its own copy of what it has so far
            current = {topic: detach(data) for topic, data in current.items()}
        if t_current is not None:
            yield self._frame(t_current, current)

    def _frame(self, t: int, msgs: dict[str, bytes]) -> Frame:
        missing = [topic for topic in _FRAME_TOPICS if topic not in msgs]
        if missing:
            raise FormatError(f"{self.path}: frame at {t} ns lacks {', '.join(missing)}")
        try:
            return Frame(timestamp_ns=t, sensor_pose=codec.decode_tf(msgs[TF_TOPIC]),
                         points=codec.decode_points(msgs[POINTS_TOPIC]),
                         objects=codec.decode_objects(msgs[OBJECTS_TOPIC]))
        except _UNDECODABLE as e:
            raise FormatError(f"{self.path}: frame at {t} ns does not decode ({e})") from None

    def iter_objects(self) -> Iterator[tuple[int, tuple[ObjectLabel, ...]]]:
        """(timestamp_ns, labels) per frame, without decoding points."""
        channel = {cid: t for cid, t in self._frame_channels.items() if t == OBJECTS_TOPIC}
        for _, t, data in self._iter_messages(channel):
            try:
                yield t, codec.decode_objects(data)
            except _UNDECODABLE as e:
                raise FormatError(f"{self.path}: labels at {t} ns do not decode ({e})") from None

    def verify(self) -> tuple[dict[str, int], int]:
        """Read the whole file: the data section's CRC, every chunk's CRC, and every message of
        every required topic decoded, in increasing time on each topic.

        Returns
        -------
        counts : dict of topic to the number of messages found in the chunks
        points : int
            Points over all frames.
        """
        try:  # the CRC over the records outside chunks too (the metadata record)
            if self._summary.summary_start:
                check_data_section(self._file, self._summary.summary_start)
        except CrcError as e:
            raise CorruptFileError(f"{self.path}: {e}") from None
        except (ChunkError, struct.error) as e:
            raise FormatError(f"{self.path}: corrupt MCAP data ({e})") from None
        counts = dict.fromkeys(REQUIRED_TOPICS, 0)
        last = dict.fromkeys(REQUIRED_TOPICS, -1)
        points = 0
        for topic, t, data in self._iter_messages(self._topic_channels):
            if t <= last[topic]:
                raise FormatError(f"{self.path}: {topic} message {counts[topic] + 1} at {t} ns is not "
                                  f"after the one before ({last[topic]} ns)")
            try:
                value = _DECODERS[topic](data)
            except _UNDECODABLE as e:
                raise FormatError(f"{self.path}: {topic} message {counts[topic] + 1} at {t} ns does "
                                  f"not decode ({e})") from None
            if topic == POINTS_TOPIC:
                points += len(value)
            counts[topic] += 1
            last[topic] = t
        return counts, points


class Dataset:
    """A dataset folder: ``dataset.yaml`` plus ``sequences/*.mcap``.

    Nothing but the manifest is read on opening; sequences open on demand.
    """

    def __init__(self, root: Path):
        self.root = Path(root)
        self.manifest: Manifest = load_manifest(self.root)
        self._files = {s.id: s.file for s in self.manifest.sequences}
        self._frames = {s.id: s.frames for s in self.manifest.sequences}
        self._sequences_dir = self.root / SEQUENCES_DIR

    @property
    def sequence_ids(self) -> list[str]:
        return [s.id for s in self.manifest.sequences]

    def path_of(self, sequence_id: str) -> Path:
        try:
            return self._sequences_dir / self._files[sequence_id]
        except KeyError:
            raise ManifestError(f"{self.root}: no sequence {sequence_id!r} in the manifest") from None

    def open(self, sequence_id: str) -> SequenceReader:
        """The sequence's reader; its frame count must agree with the manifest's."""
        path = self.path_of(sequence_id)
        try:
            reader = SequenceReader(path)
        except (FormatError, OSError):
            if not path.is_file():  # asked only when opening fails: one system call less a file
                raise ManifestError(missing_sequence(self.root, self._files[sequence_id])) from None
            raise
        want = self._frames[sequence_id]
        if reader.num_frames != want:
            reader.close()
            raise ManifestError(f"{path}: {reader.num_frames} frames, the manifest says {want}")
        return reader

    def frames(self, sequence_id: str) -> Iterator[Frame]:
        """Stream the frames of one sequence."""
        with self.open(sequence_id) as r:
            yield from r

    def split(self, name: str) -> list[str]:
        if name not in self.manifest.splits:
            raise ManifestError(f"{self.root}: no split {name!r}; has {', '.join(self.manifest.splits)}")
        return list(self.manifest.splits[name])

    def verify_checksums(self) -> None:
        """Raise :class:`ChecksumError` for the first file whose sha256 differs from the manifest."""
        for s in self.manifest.sequences:
            path = self._sequences_dir / s.file
            if not path.is_file():
                raise ManifestError(missing_sequence(self.root, s.file))
            problem = checksum_problem(path, s.sha256)
            if problem:
                raise ChecksumError(problem)
