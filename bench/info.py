"""``skyscan info`` and ``skyscan validate``: what a dataset holds, and whether it is sound."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

from skyscan.format import Dataset, validate_dataset
from skyscan.taxonomy import CONFUSER_NAMES, DRONE_ID, class_by_id


def dataset_summary(root: Path, min_points: int = 5) -> dict:
    """Counts over a dataset, reading only the manifest and the label topic.

    Returns
    -------
    dict
        ``sequences``, ``frames``, ``points``, ``splits`` (name -> count), and ``classes``:
        class name -> {``labels`` (object-frames), ``tracks`` (distinct objects), ``visible``
        (object-frames with points), ``scanned`` (object-frames with at least ``min_points``
        points: enough to form a cluster), ``points`` (returns on those objects)}; ``confusers``:
        the names of the confuser classes (drone-sized not-drones, ``skyscan.taxonomy``) present.
    """
    ds = Dataset(root)
    m = ds.manifest
    labels, visible, scanned, points = Counter(), Counter(), Counter(), Counter()
    tracks: dict[str, set] = {}
    for sid in ds.sequence_ids:
        with ds.open(sid) as r:
            for _, objects in r.iter_objects():
                for o in objects:
                    name = class_by_id(o.class_id).name
                    labels[name] += 1
                    visible[name] += int(o.visible)
                    scanned[name] += int(o.num_points >= min_points)
                    points[name] += o.num_points
                    tracks.setdefault(name, set()).add((sid, o.track_id))
    classes = {
        name: {"labels": labels[name], "tracks": len(tracks[name]), "visible": visible[name],
               "scanned": scanned[name], "points": points[name]}
        for name in sorted(labels, key=lambda n: -labels[n])
    }
    return {
        "name": m.name, "dataset_version": m.dataset_version, "format_version": m.format_version,
        "skyscan_version": m.skyscan_version, "preset": m.preset, "seed": m.seed,
        "sequences": len(m.sequences), "frames": sum(s.frames for s in m.sequences),
        "points": sum(s.points for s in m.sequences),
        "splits": {k: len(v) for k, v in m.splits.items()}, "min_points": min_points,
        "classes": classes, "confusers": [n for n in classes if n in CONFUSER_NAMES],
    }


def _role(name: str) -> str:
    if name == class_by_id(DRONE_ID).name:
        return "target"
    return "confuser" if name in CONFUSER_NAMES else "other"


def format_summary(s: dict) -> str:
    lines = [
        f"dataset   {s['name']} v{s['dataset_version']} (format {s['format_version']}, "
        f"skyscan {s['skyscan_version']}, preset {s['preset'] or '-'}, seed {s['seed']})",
        f"sequences {s['sequences']}" + (
            " (" + ", ".join(f"{k} {v}" for k, v in s["splits"].items()) + ")" if s["splits"] else ""),
        f"frames    {s['frames']}",
        f"points    {s['points']}",
        "",
        f"{'class':<10} {'role':<8} {'tracks':>8} {'labels':>8} {'visible':>8} {'scanned':>8} {'points':>10}",
    ]
    total = {k: 0 for k in ("tracks", "labels", "visible", "scanned", "points")}
    for name, c in s["classes"].items():
        lines.append(f"{name:<10} {_role(name):<8} {c['tracks']:>8} {c['labels']:>8} {c['visible']:>8} "
                     f"{c['scanned']:>8} {c['points']:>10}")
        for k in total:
            total[k] += c[k]
    lines.append(f"{'all':<10} {'':<8} {total['tracks']:>8} {total['labels']:>8} {total['visible']:>8} "
                 f"{total['scanned']:>8} {total['points']:>10}")
    lines.append(f"(labels: object-frames; visible: with >= 1 point; scanned: with >= "
                 f"{s['min_points']} points)")
    if s.get("confusers"):
        lines.append(f"(confusers: drone-sized not-drones: {', '.join(s['confusers'])}; the binary task "
                     "is drone vs everything else)")
    return "\n".join(lines)


def run_validate(root: Path, checksums: bool) -> tuple[bool, str]:
    report = validate_dataset(root, checksums=checksums)
    lines = [f"warning: {w}" for w in report.warnings]
    if report.ok:
        lines.append(f"{root}: valid ({report.sequences} sequences, {report.frames} frames"
                     f"{', checksums verified' if checksums else ''})")
    else:
        lines += [f"error: {p}" for p in report.problems]
        lines.append(f"{root}: INVALID ({len(report.problems)} problem(s))")
    return report.ok, "\n".join(lines)
