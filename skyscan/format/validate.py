"""Check a dataset folder: structure, versions, required topics, counts and (optionally) checksums."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ..errors import FormatError
from .atomic import checksum_problem
from .manifest import SEQUENCES_DIR, load_manifest, missing_sequence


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
    """Validate ``root``; a manifest that cannot be read at all is the one problem reported."""
    from .reader import SequenceReader  # reader imports manifest; keep the module graph acyclic

    root = Path(root)
    report = ValidationReport(root=root)
    try:
        manifest = load_manifest(root)
    except FormatError as e:
        report.problems.append(str(e))
        return report
    seq_dir = root / SEQUENCES_DIR
    listed = set()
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
                report.frames += r.num_frames
        except FormatError as e:
            report.problems.append(str(e))
            continue
        if checksums:
            problem = checksum_problem(path, rec.sha256)
            if problem:
                report.problems.append(problem)
        report.sequences += 1
    if seq_dir.is_dir():
        for extra in sorted(p.name for p in seq_dir.iterdir()):
            if extra not in listed:
                report.warnings.append(f"{seq_dir / extra}: not in the manifest (ignored)")
    return report
