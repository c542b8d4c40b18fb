"""Write frames of a real recording as an unlabelled skyscan dataset.

An imported recording has no ground truth: every point's ``instance`` and ``class_id`` are 0, no
frame has object labels, and the manifest says ``labelled: false``; every method runs on it, and
every metric that needs no ground truth (timings, detections, track lengths) can be reported.
"""

from __future__ import annotations

import hashlib
import re
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np
import yaml

from skyscan.format import DatasetWriter, Manifest, SequenceWriter
from skyscan.frame import Frame, Points, SequenceInfo
from skyscan.version import FORMAT_VERSION, __version__

#: SPDX's word for "nobody has said": the recording's own terms apply.
UNKNOWN_LICENCE = "NOASSERTION"


def unlabelled_points(xyz: np.ndarray, intensity: np.ndarray, ring: np.ndarray,
                      t_offset_ns: np.ndarray) -> Points:
    """Points of a recording: the given fields, cast to the format's dtypes; no ground truth."""
    n = len(xyz)
    return Points(xyz=np.ascontiguousarray(xyz, dtype=np.float32),
                  intensity=np.ascontiguousarray(intensity, dtype=np.float32),
                  ring=np.ascontiguousarray(ring, dtype=np.uint16),
                  t_offset_ns=np.ascontiguousarray(t_offset_ns, dtype=np.uint32),
                  instance=np.zeros(n, np.uint32), class_id=np.zeros(n, np.uint8))


def sequence_id(name: str) -> str:
    """A file-safe sequence id from a bag or capture name."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", name).strip("-.") or "recording"


def write_recording(out: Path, sequences: Iterable[tuple[str, Iterable[Frame]]], *, source: dict,
                    sensor: str, generator: str, datasheet: dict[str, str],
                    on_sequence: Callable[[str], None] | None = None, overwrite: bool = False) -> Manifest:
    """Write ``(sequence id, frames)`` pairs to a new dataset folder ``out``.

    An import is not resumable: if it fails (a message that does not decode, Ctrl-C), what it
    wrote is removed again, so that the same command can simply be rerun.

    Parameters
    ----------
    source : dict
        What was imported and how (file, topic, model); it is the dataset's config.
    sensor : str
        Sensor model name for the sequence metadata ("unknown" when the recording does not say).
    generator : str
        Name of the importer, recorded in every file.
    """
    config = {"import": source}
    config_yaml = yaml.safe_dump(config, sort_keys=False)
    digest = hashlib.sha256(config_yaml.encode()).hexdigest()
    out = Path(out)
    existed = out.exists()
    writer = DatasetWriter(out, digest, mode="overwrite" if overwrite else "new", resumable=False)
    order = []
    try:
        for sid, frames in sequences:
            info = SequenceInfo(sequence_id=sid, format_version=FORMAT_VERSION,
                                skyscan_version=__version__, generator=generator, preset="", seed=0,
                                config_sha256=digest, sensor=sensor)
            with SequenceWriter(writer.sequence_path(sid), info, config_yaml, box_lifetime_ns=0) as w:
                for frame in frames:
                    w.write(frame)
            writer.add(w.record)
            order.append(sid)
            if on_sequence:
                on_sequence(sid)
        return writer.finish(name=out.name, dataset_version="1", seed=0, preset="", config=config,
                             order=order, splits={"test": order}, labelled=False,
                             licence=UNKNOWN_LICENCE, datasheet=datasheet)
    except BaseException:
        writer.discard(remove_root=not existed)
        raise
