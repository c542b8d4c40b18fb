"""Predictions of a run: one MCAP file per sequence, ``predictions/<sequence>.mcap``.

A method's :class:`~skyscan.results.FrameResult` per frame, stored so that a run overlays its dataset
in Foxglove (same log times as the dataset's frames):

| topic | schema | content |
|---|---|---|
| ``/pred/detections`` | ``skyscan.Detections`` (jsonschema) | scored clusters (sensor frame) and the cluster id of every point |
| ``/pred/tracks`` | ``skyscan.Tracks`` (jsonschema) | track states (world frame) with covariance |
| ``/pred/tracks/boxes`` | ``foxglove.SceneUpdate`` | one cube per track, world frame, entity id = ``track-<id>`` |

A metadata record ``skyscan.predictions`` names the sequence, method and format version. Wall-clock
timings are *not* stored here (they live in the run's ``timings.csv``), so the same method, data and
seed give byte-identical prediction files whatever machine or executor ran them. Files are written
under a temporary name and renamed when complete.
"""

from __future__ import annotations

import base64
import hashlib
import json
import struct
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.CubePrimitive_pb2 import CubePrimitive
from foxglove_schemas_protobuf.Pose_pb2 import Pose
from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from foxglove_schemas_protobuf.TextPrimitive_pb2 import TextPrimitive
from foxglove_schemas_protobuf.Vector3_pb2 import Vector3
from google.protobuf.duration_pb2 import Duration
from google.protobuf.message import DecodeError
from google.protobuf.timestamp_pb2 import Timestamp
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer
from zstandard import ZstdError

from ..errors import FormatError
from ..results import DETECTION_FIELDS, Detections, FrameResult, TrackState
from ..version import FORMAT_VERSION, __version__
from .atomic import commit, temp_path
from .lean import ChunkError, CrcError, summary_section
from .manifest import check_format_version
from .reader import check_container
from .topics import SENSOR_FRAME, WORLD_FRAME, file_descriptor_set

DETECTIONS_TOPIC = "/pred/detections"
TRACKS_TOPIC = "/pred/tracks"
TRACK_BOXES_TOPIC = "/pred/tracks/boxes"
METADATA_NAME = "skyscan.predictions"
PREDICTIONS_DIR = "predictions"

_STATUS_COLOR = {"tentative": (1.0, 0.85, 0.1, 0.5), "confirmed": (0.1, 0.9, 1.0, 0.6),
                 "coasting": (0.7, 0.7, 0.7, 0.4)}

DETECTIONS_JSONSCHEMA = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "skyscan.Detections",
    "description": "A method's scored clusters of one frame, sensor frame (see skyscan.results).",
    "type": "object",
    "required": ["timestamp_ns", "frame_id", "num_points", "clusters", "detections"],
    "properties": {
        "timestamp_ns": {"type": "integer"},
        "frame_id": {"type": "string"},
        "num_points": {"type": "integer", "description": "points in the frame"},
        "clusters": {"type": "string", "description": "base64 of int32 little-endian cluster id per "
                                                      "point, -1 = none"},
        "detections": {"type": "object", "description": "columns center (m), extent (m), "
                                                        "num_points, score in [0, 1]"},
    },
}

TRACKS_JSONSCHEMA = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "skyscan.Tracks",
    "description": "A method's track states after one frame, world frame (see skyscan.results).",
    "type": "object",
    "required": ["timestamp_ns", "frame_id", "tracks"],
    "properties": {
        "timestamp_ns": {"type": "integer"},
        "frame_id": {"type": "string"},
        "tracks": {"type": "array", "items": {
            "type": "object",
            "required": ["track_id", "position", "velocity", "covariance", "status", "score"],
            "properties": {"track_id": {"type": "integer", "minimum": 1},
                           "position": {"type": "array", "description": "m"},
                           "velocity": {"type": "array", "description": "m/s"},
                           "covariance": {"type": "array", "description": "6 x 6, m² and (m/s)²"},
                           "status": {"enum": ["tentative", "confirmed", "coasting"]},
                           "score": {"type": "number"}}}},
    },
}


@dataclass(frozen=True)
class PredictionsInfo:
    """The ``skyscan.predictions`` metadata record of one predictions file."""

    sequence_id: str
    method: str
    format_version: str = FORMAT_VERSION
    skyscan_version: str = __version__


def _ts(ns: int) -> Timestamp:
    return Timestamp(seconds=ns // 1_000_000_000, nanos=ns % 1_000_000_000)


def encode_detections(result: FrameResult) -> bytes:
    det = result.detections
    doc = {
        "timestamp_ns": int(result.timestamp_ns), "frame_id": SENSOR_FRAME,
        "num_points": int(len(result.clusters)),
        "clusters": base64.b64encode(result.clusters.astype("<i4").tobytes()).decode(),
        "detections": {k: getattr(det, k).tolist() for k in DETECTION_FIELDS},
    }
    return json.dumps(doc, separators=(",", ":")).encode()


def decode_detections(data: bytes) -> tuple[int, np.ndarray, Detections]:
    """(timestamp_ns, clusters int32 (N,), Detections) from a ``/pred/detections`` message."""
    doc = json.loads(bytes(data))
    clusters = np.frombuffer(base64.b64decode(doc["clusters"]), dtype="<i4").astype(np.int32)
    if len(clusters) != doc["num_points"]:
        raise ValueError(f"clusters has {len(clusters)} entries, num_points says {doc['num_points']}")
    cols = {}
    for k, (dtype, tail, _, _) in DETECTION_FIELDS.items():
        cols[k] = np.asarray(doc["detections"][k], dtype=dtype).reshape((-1, *tail))
    return int(doc["timestamp_ns"]), clusters, Detections(**cols)


def encode_tracks(result: FrameResult) -> bytes:
    doc = {"timestamp_ns": int(result.timestamp_ns), "frame_id": WORLD_FRAME, "tracks": [
        {"track_id": int(t.track_id), "position": np.asarray(t.position, float).tolist(),
         "velocity": np.asarray(t.velocity, float).tolist(),
         "covariance": np.asarray(t.covariance, float).tolist(), "status": t.status,
         "score": float(t.score)} for t in result.tracks]}
    return json.dumps(doc, separators=(",", ":")).encode()


def decode_tracks(data: bytes) -> tuple[int, tuple[TrackState, ...]]:
    doc = json.loads(bytes(data))
    tracks = tuple(TrackState(track_id=int(t["track_id"]), position=np.asarray(t["position"], float),
                              velocity=np.asarray(t["velocity"], float),
                              covariance=np.asarray(t["covariance"], float), status=str(t["status"]),
                              score=float(t["score"])) for t in doc["tracks"])
    return int(doc["timestamp_ns"]), tracks


def encode_track_boxes(result: FrameResult, lifetime_ns: int) -> bytes:
    """A ``foxglove.SceneUpdate``: per track a cube two position sigmas wide (0.3–3 m), world frame."""
    entities = []
    for t in result.tracks:
        sigma = np.sqrt(np.clip(np.diag(np.asarray(t.covariance, float))[:3], 0.0, None))
        sx, sy, sz = np.clip(4.0 * sigma, 0.3, 3.0)
        x, y, z = (float(v) for v in t.position)
        r, g, b, a = _STATUS_COLOR[t.status]
        entities.append(SceneEntity(
            timestamp=_ts(result.timestamp_ns), frame_id=WORLD_FRAME, id=f"track-{t.track_id}",
            lifetime=Duration(seconds=lifetime_ns // 1_000_000_000, nanos=lifetime_ns % 1_000_000_000),
            cubes=[CubePrimitive(pose=Pose(position=Vector3(x=x, y=y, z=z),
                                           orientation=Quaternion(x=0, y=0, z=0, w=1)),
                                 size=Vector3(x=float(sx), y=float(sy), z=float(sz)),
                                 color=Color(r=r, g=g, b=b, a=a))],
            texts=[TextPrimitive(pose=Pose(position=Vector3(x=x, y=y, z=z + float(sz) / 2 + 0.3),
                                           orientation=Quaternion(x=0, y=0, z=0, w=1)),
                                 billboard=True, font_size=14, scale_invariant=True,
                                 color=Color(r=1, g=1, b=1, a=1),
                                 text=f"track {t.track_id} ({t.status})")],
        ))
    return SceneUpdate(entities=entities).SerializeToString()


class PredictionsWriter:
    """Write one sequence's predictions to ``path``; the file appears only once complete.

    Parameters
    ----------
    path : Path
        Final ``predictions/<sequence>.mcap`` path.
    info : PredictionsInfo
    box_lifetime_ns : int
        Lifetime of each track box in Foxglove (about 1.5 frame periods), so ended tracks vanish.
    """

    def __init__(self, path: Path, info: PredictionsInfo, box_lifetime_ns: int = 150_000_000):
        self.path = Path(path)
        self.info = info
        self.box_lifetime_ns = int(box_lifetime_ns)
        self.frames = 0
        self._last_ns = -1

    def __enter__(self) -> "PredictionsWriter":
        self._tmp = temp_path(self.path)
        self._file = open(self._tmp, "wb")
        self._mcap = Writer(self._file, compression=CompressionType.ZSTD)
        self._mcap.start(profile="", library=f"skyscan {self.info.skyscan_version}")
        self._ch = {}
        for topic, title, schema in ((DETECTIONS_TOPIC, "skyscan.Detections", DETECTIONS_JSONSCHEMA),
                                     (TRACKS_TOPIC, "skyscan.Tracks", TRACKS_JSONSCHEMA)):
            sid = self._mcap.register_schema(title, "jsonschema", json.dumps(schema).encode())
            self._ch[topic] = self._mcap.register_channel(topic, "json", sid)
        sid = self._mcap.register_schema(SceneUpdate.DESCRIPTOR.full_name, "protobuf",
                                         file_descriptor_set(SceneUpdate))
        self._ch[TRACK_BOXES_TOPIC] = self._mcap.register_channel(TRACK_BOXES_TOPIC, "protobuf", sid)
        return self

    def write(self, result: FrameResult) -> None:
        """Append one frame's result; timestamps must increase strictly."""
        t = int(result.timestamp_ns)
        if t <= self._last_ns:
            raise ValueError(f"{self.path.name}: result timestamps must increase, got {t} after "
                             f"{self._last_ns}")
        self._last_ns = t
        for topic, data in ((DETECTIONS_TOPIC, encode_detections(result)),
                            (TRACKS_TOPIC, encode_tracks(result)),
                            (TRACK_BOXES_TOPIC, encode_track_boxes(result, self.box_lifetime_ns))):
            self._mcap.add_message(self._ch[topic], log_time=t, publish_time=t, data=data,
                                   sequence=self.frames)
        self.frames += 1

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is not None:
            self._file.close()
            self._tmp.unlink(missing_ok=True)
            return
        meta = {k: str(v) for k, v in asdict(self.info).items()}
        meta["frames"] = str(self.frames)
        self._mcap.add_metadata(METADATA_NAME, meta | {"sha256": _metadata_digest(meta)})
        self._mcap.finish()
        self._file.close()
        commit(self._tmp, self.path)


def _metadata_digest(meta: dict[str, str]) -> str:
    """sha256 of the metadata record's other fields: the mcap package's writer records no CRC of
    the data section, and the record lies outside every chunk."""
    return hashlib.sha256(json.dumps({k: v for k, v in meta.items() if k != "sha256"},
                                     sort_keys=True).encode()).hexdigest()


def read_predictions(path: Path) -> tuple[PredictionsInfo, list[FrameResult]]:
    """The metadata and every frame's result (without timings) of a predictions file.

    Raises
    ------
    FormatError
        For a missing, foreign, truncated or malformed file, naming it.
    """
    path = Path(path)
    check_container(path)
    try:
        with open(path, "rb") as f:
            summary_section(f)  # its CRC: the mcap package checks only the chunks'
            f.seek(0)
            reader = make_reader(f, validate_crcs=True)  # a flipped byte is an error, not a score
            meta = next((m.metadata for m in reader.iter_metadata() if m.name == METADATA_NAME), None)
            if meta is None:
                raise FormatError(f"{path}: no '{METADATA_NAME}' metadata record; not a predictions file")
            if "sha256" in meta and _metadata_digest(meta) != meta["sha256"]:  # older files have none
                raise FormatError(f"{path}: the '{METADATA_NAME}' metadata record does not match its "
                                  "sha256; the file is damaged")
            check_format_version(meta.get("format_version", "?"), str(path))
            info = PredictionsInfo(sequence_id=meta["sequence_id"], method=meta["method"],
                                   format_version=meta["format_version"],
                                   skyscan_version=meta["skyscan_version"])
            dets: dict[int, tuple[np.ndarray, Detections]] = {}
            tracks: dict[int, tuple[TrackState, ...]] = {}
            for _, channel, message in reader.iter_messages(topics=[DETECTIONS_TOPIC, TRACKS_TOPIC]):
                if channel.topic == DETECTIONS_TOPIC:
                    t, clusters, d = decode_detections(message.data)
                    dets[t] = (clusters, d)
                else:
                    t, tr = decode_tracks(message.data)
                    tracks[t] = tr
    except FormatError:
        raise
    except CrcError as e:
        raise FormatError(f"{path}: {e}") from None
    except (McapError, ChunkError, ValueError, KeyError, TypeError, struct.error, ZstdError, DecodeError) as e:
        raise FormatError(f"{path}: unreadable predictions ({type(e).__name__}: {e})") from None
    except (OverflowError, MemoryError, OSError) as e:  # the mcap package trusts the file's sizes
        raise FormatError(f"{path}: unreadable predictions ({type(e).__name__}: {e or 'out of memory'}; "
                          "a size or offset in the file is impossible: it is damaged)") from None
    if set(dets) != set(tracks):
        raise FormatError(f"{path}: {DETECTIONS_TOPIC} and {TRACKS_TOPIC} cover different frames")
    results = [FrameResult(timestamp_ns=t, clusters=dets[t][0], detections=dets[t][1],
                           tracks=tracks[t]) for t in sorted(dets)]
    if str(len(results)) != meta.get("frames", str(len(results))):
        raise FormatError(f"{path}: holds {len(results)} frames, its metadata says {meta['frames']}")
    return info, results
