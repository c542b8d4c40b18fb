"""Write sequence files (one MCAP per sequence) and dataset folders."""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

from ..frame import Frame, SequenceInfo
from ..version import FORMAT_VERSION
from . import codec
from .atomic import commit, temp_path
from .lean_writer import LeanWriter
from .manifest import SequenceRecord
from .topics import (
    BOXES_TOPIC,
    CONFIG_ATTACHMENT,
    METADATA_NAME,
    OBJECT_LABELS_JSONSCHEMA,
    OBJECT_LABELS_SCHEMA,
    OBJECTS_TOPIC,
    POINTS_TOPIC,
    PROTO_SCHEMAS,
    TF_TOPIC,
    file_descriptor_set,
)

_LABELS_SCHEMA = json.dumps(OBJECT_LABELS_JSONSCHEMA).encode()

#: zstd chunks of about 4 MiB: a few frames each, so reading streams a chunk at a time.
CHUNK_SIZE = 4 * 1024 * 1024


class SequenceWriter:
    """Write one sequence to ``path`` in format v1; the file appears only once complete.

    Use as a context manager: frames go in with :meth:`write`, to a hidden temporary name beside
    ``path``; on a clean exit the file is finished and renamed into place in one step (a reader sees
    no file or the whole one) and :attr:`record` is set; on an exception the temporary file is
    removed and whatever was at ``path`` before is left as it was.

    The file is *not* fsynced (an fsync per file would cost a dataset of small files about a third
    of its generation time): a sequence lost to a power cut fails its journalled checksum and
    ``--resume`` redoes it, and :meth:`DatasetWriter.finish` flushes every file to disk before it
    writes the manifest that names them.

    Parameters
    ----------
    path : Path
        Final ``.mcap`` path.
    info : SequenceInfo
        Becomes the ``skyscan`` metadata record.
    config_yaml : str
        The resolved config, attached as ``config.yaml``.
    box_lifetime_ns : int
        Lifetime of each box in Foxglove, so that ended tracks vanish (0 = forever).
    """

    def __init__(self, path: Path, info: SequenceInfo, config_yaml: str, box_lifetime_ns: int):
        self.path = Path(path)
        self.info = info
        self.config_yaml = config_yaml
        self.box_lifetime_ns = int(box_lifetime_ns)
        self.record: SequenceRecord | None = None
        self._frames = 0
        self._points = 0
        self._last_ns = -1

    def __enter__(self) -> "SequenceWriter":
        self._tmp = temp_path(self.path)
        self._file = open(self._tmp, "wb")
        # zstd chunks with CRCs and the data section's CRC (so the metadata record has one too):
        # the bytes of mcap.writer.Writer(..., enable_data_crcs=True), written by the lean writer
        self._mcap = LeanWriter(self._file, f"skyscan {self.info.skyscan_version}", CHUNK_SIZE)
        self._channels = {}
        for topic, cls in PROTO_SCHEMAS.items():
            sid = self._mcap.register_schema(cls.DESCRIPTOR.full_name, "protobuf",
                                             file_descriptor_set(cls))
            self._channels[topic] = self._mcap.register_channel(topic, "protobuf", sid)
        sid = self._mcap.register_schema(OBJECT_LABELS_SCHEMA, "jsonschema", _LABELS_SCHEMA)
        self._channels[OBJECTS_TOPIC] = self._mcap.register_channel(OBJECTS_TOPIC, "json", sid)
        return self

    def write(self, frame: Frame) -> None:
        """Append one frame; timestamps must increase strictly."""
        t = int(frame.timestamp_ns)
        if t <= self._last_ns:
            raise ValueError(f"{self.path.name}: frame timestamps must increase, got {t} after "
                             f"{self._last_ns}")
        self._last_ns = t
        messages = (
            (TF_TOPIC, codec.encode_tf(frame.sensor_pose, t)),
            (POINTS_TOPIC, codec.encode_points(frame.points, t)),
            (BOXES_TOPIC, codec.encode_boxes(frame.objects, t, self.box_lifetime_ns)),
            (OBJECTS_TOPIC, codec.encode_objects(frame.objects, t)),
        )
        for topic, data in messages:
            self._mcap.add_message(self._channels[topic], log_time=t, data=data, publish_time=t,
                                   sequence=self._frames)
        self._frames += 1
        self._points += len(frame.points)

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is not None:
            self._discard()
            return
        try:
            meta = {k: str(v) for k, v in asdict(self.info).items()}
            meta["frames"] = str(self._frames)
            self._mcap.add_metadata(METADATA_NAME, meta)
            self._mcap.add_attachment(create_time=0, log_time=0, name=CONFIG_ATTACHMENT,
                                      media_type="application/yaml", data=self.config_yaml.encode())
            self._mcap.finish()
            self._file.close()
            digest = self._mcap.sha256
            commit(self._tmp, self.path, sync=False)  # see the class docstring: no fsync here
        except BaseException:  # a full disk while finishing: leave nothing behind
            self._discard()
            raise
        self.record = SequenceRecord(id=self.info.sequence_id, file=self.path.name,
                                     frames=self._frames, points=self._points, sha256=digest)

    def _discard(self) -> None:
        self._file.close()
        self._tmp.unlink(missing_ok=True)


def write_sequence(path: Path, info: SequenceInfo, frames, config_yaml: str,
                   box_lifetime_ns: int = 0) -> SequenceRecord:
    """Write an iterable of frames as one sequence file and return its manifest record."""
    with SequenceWriter(path, info, config_yaml, box_lifetime_ns) as w:
        for frame in frames:
            w.write(frame)
    assert w.record is not None
    return w.record


__all__ = ["FORMAT_VERSION", "SequenceRecord", "SequenceWriter", "write_sequence"]
