"""Check a dataset folder: structure, versions, required topics and their schemas, every chunk's CRC,
every message decoded, counts against the manifest and (optionally) checksums."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import yaml

from ..errors import FormatError
from .atomic import checksum_problem
from .manifest import MANIFEST_NAME, SEQUENCES_DIR, load_manifest, missing_sequence
from .reader import SequenceReader
from .topics import CONFIG_ATTACHMENT, POINTS_TOPIC


@dataclass
class ValidationReport:
    """Every problem found, each naming its file; ``ok`` when there is none."""

    root: Path
    sequences: int = 0
    frames: int = 0
    problems: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.problems


def validate_dataset(root: Path, checksums: bool = False) -> ValidationReport:
    """Validate ``root``; a manifest that cannot be read at all is the one problem reported.

    Every sequence file is read whole (see :meth:`SequenceReader.verify`), so this costs about
    as much as reading the dataset once; ``checksums`` adds a sha256 of every file.
    """
    root = Path(root)
    report = ValidationReport(root=root)
    try:
        manifest = load_manifest(root)
    except FormatError as e:
        report.problems.append(str(e))
        return report
    seq_dir = root / SEQUENCES_DIR
    listed = set()
    parsed: dict[str, object] = {}  # each distinct config.yaml text, parsed once
    unlike: list[Path] = []  # files whose config is not the manifest's
    for rec in manifest.sequences:
        path = seq_dir / rec.file
        listed.add(rec.file)
        if not path.is_file():
            report.problems.append(missing_sequence(root, rec.file))
            continue
        try:
            with SequenceReader(path) as r:
                if r.info.sequence_id != rec.id:
                    report.problems.append(f"{path}: metadata says sequence {r.info.sequence_id!r}, "
                                           f"the manifest {rec.id!r}")
                if r.num_frames != rec.frames:
                    report.problems.append(f"{path}: {r.num_frames} frames, the manifest says "
                                           f"{rec.frames}")
                uneven = {t: n for t, n in r.topic_counts.items() if n != r.num_frames}
                if uneven:
                    report.problems.append(f"{path}: topics have unequal message counts {uneven}")
                found, points = r.verify()
                text = r.config_yaml()  # the attachment's CRC
                if text not in parsed:
                    try:
                        parsed[text] = yaml.safe_load(text)
                    except yaml.YAMLError:
                        parsed[text] = None
                if parsed[text] != manifest.config:
                    unlike.append(path)
                unsummarised = {t: n for t, n in found.items() if n != r.topic_counts[t]}
                if unsummarised:
                    report.problems.append(f"{path}: the chunks hold {unsummarised} messages, the "
                                           f"summary's statistics say "
                                           f"{ {t: r.topic_counts[t] for t in unsummarised} }")
                if points != rec.points:
                    report.problems.append(f"{path}: {points} points on {POINTS_TOPIC}, the "
                                           f"manifest says {rec.points}")
                report.frames += r.num_frames
        except FormatError as e:
            report.problems.append(str(e))
            continue
        if checksums:
            problem = checksum_problem(path, rec.sha256)
            if problem:
                report.problems.append(problem)
        report.sequences += 1
    if unlike:  # the manifest's copy of the config, which nothing else covers, changed
        report.problems.append(f"{root / MANIFEST_NAME}: its config is not the {CONFIG_ATTACHMENT} that "
                               f"{len(unlike)} sequence file(s) were written from ({unlike[0].name}"
                               f"{', …' if len(unlike) > 1 else ''}); the manifest was edited or damaged")
    if seq_dir.is_dir():
        for extra in sorted(p.name for p in seq_dir.iterdir()):
            if extra not in listed:
                report.warnings.append(f"{seq_dir / extra}: not in the manifest (ignored)")
    return report
