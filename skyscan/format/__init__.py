"""The skyscan MCAP dataset format, version 1 (see DESIGN.md and the README).

A dataset is a folder with ``dataset.yaml`` and ``sequences/<id>.mcap``; each sequence file carries
``/lidar/points`` (foxglove.PointCloud), ``/labels/boxes`` (foxglove.SceneUpdate), ``/labels/objects``
(JSON, schema ``skyscan.ObjectLabels``) and ``/tf`` (foxglove.FrameTransform), a ``skyscan``
metadata record and the resolved config as the attachment ``config.yaml``.
"""

from .dataset_writer import JOURNAL_NAME, DatasetWriter, exclusive
from .manifest import MANIFEST_NAME, SEQUENCES_DIR, Manifest, check_format_version, load_manifest, \
    save_manifest
from .reader import Dataset, SequenceReader, check_container
from .topics import REQUIRED_TOPICS
from .validate import ValidationReport, validate_dataset
from .writer import SequenceRecord, SequenceWriter, write_sequence

__all__ = [
    "DatasetWriter", "JOURNAL_NAME", "MANIFEST_NAME", "REQUIRED_TOPICS", "SEQUENCES_DIR", "Dataset", "Manifest", "SequenceReader",
    "SequenceRecord", "SequenceWriter", "ValidationReport", "check_container", "check_format_version",
    "exclusive", "load_manifest", "save_manifest", "validate_dataset", "write_sequence",
]
