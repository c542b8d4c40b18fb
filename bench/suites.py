"""Frozen benchmark suites: ``leaderboards/<suite>/suite.yaml``.

A suite fixes everything a number on a leaderboard depends on: the datasets (preset, dataset
version, seeds), the protocol (which sequences train and test, random shuffles, match threshold,
range bins), the metric columns and the ranking column. Which methods it ranks is not frozen: by
default every registered method, so a plugin is ranked without any change to skyscan.

A suite is never edited: its file's sha256 is recorded in :data:`FROZEN` under its name and
version, and loading a file that no longer matches is an error. A change is a new version (a new
file, a new entry here); results cite the name, version and hash.
"""

from __future__ import annotations

import fnmatch
import hashlib
from dataclasses import dataclass, field
from pathlib import Path

from skyscan.config import from_dict, read_yaml
from skyscan.errors import ConfigError

SUITE_FILE = "suite.yaml"
#: leaderboards/ of the source tree (an editable install; or give a suite.yaml path).
LEADERBOARDS_DIR = Path(__file__).resolve().parents[1] / "leaderboards"

#: sha256 of every published suite file, by (name, version).
FROZEN: dict[tuple[str, int], str] = {
    ("quick", 1): "73581711c2e6d139c024b9a75398f681680cd1bfa7b9025318d219064b4d8bc4",
    ("paper", 1): "201fbf8ca3c29a1408a9c460f3537e3ed8f910709218d5b9820de08edf258127",
    ("range", 1): "11e630a9c57b7b1455d74168d23f40d4b5f777a24c75ec7b7f8b586d40e27ff3",
    ("quick", 2): "2242bb0df4aa7674df6f9c439de1ecfdad3ae2d3af2696d59e36a51d45ced87a",
    ("quick", 3): "884f34c09f4d7856583ac5ca7e00366989df139973763cf3535f137a80cc0c06",
    ("paper", 2): "3cb2c359a6e5264d927b28e458ea555baa3c54ca9a194c802e5eeee27fa61bcd",
    ("range", 2): "db52e4bddc88a0d0a51ec25c14009ae8a5f082b180f15b6239fbca06217411cc",
    ("hard", 1): "5438d082efdb9448c8a83998437392141c7005e5229c940d4d3a7100016175e6",
    ("tracking", 1): "02d5bdadef8873b68fd1249407077dc7b5a02e3e91046f0e433a3d7e71ba9e7e",
    ("tracking", 2): "d6fea439aa8388ad629ab7584a1a6db7c8ba03ad82d9944d7bec1be23cae9edd",
}


class SuiteError(ConfigError):
    """A suite file is unknown, malformed, or was edited after it was frozen."""


@dataclass(frozen=True)
class DatasetSpec:
    """A dataset of the suite: generated from ``preset`` once per seed."""

    preset: str
    dataset_version: str
    seeds: tuple[int, ...]

    def __post_init__(self) -> None:
        if not self.seeds:
            raise ValueError("seeds must list at least one seed")
        from ..generators.presets import preset_names  # the file names only, no generator import

        if not self.preset.endswith((".yaml", ".yml")) and self.preset not in preset_names():
            raise ValueError(f"unknown preset {self.preset!r}; presets: {', '.join(preset_names())} "
                             "(or a path to a YAML file)")


@dataclass(frozen=True)
class SplitSpec:
    """Sequences of a dataset: a split of its manifest (``all`` = every sequence), optionally only
    the groups named (sequence ids start with the group name)."""

    dataset: str
    split: str = "test"
    groups: tuple[str, ...] = ()


@dataclass(frozen=True)
class ShuffleSpec:
    """Random re-splits of the train and test sequences pooled (the paper's protocol)."""

    count: int
    test_fraction: float
    seed: int

    def __post_init__(self) -> None:
        if self.count < 1:
            raise ValueError(f"shuffles.count must be >= 1, got {self.count}")
        if not 0.0 < self.test_fraction < 1.0:
            raise ValueError(f"shuffles.test_fraction must be in (0, 1), got {self.test_fraction}")


@dataclass(frozen=True)
class TaskSpec:
    """One table of the leaderboard: every method fitted on ``train`` and run on ``test``.

    With several seeds of the test dataset, or shuffles, a method has several runs, and the table
    shows their mean and interval.
    """

    name: str
    title: str
    train: SplitSpec
    test: SplitSpec
    columns: tuple[str, ...]
    rank_by: str
    shuffles: ShuffleSpec | None = None

    def __post_init__(self) -> None:
        if self.rank_by not in self.columns:
            raise ValueError(f"task {self.name}: rank_by {self.rank_by!r} is not one of its columns")
        for c in self.columns:
            if c.count(".") != 1:
                raise ValueError(f"task {self.name}: column {c!r} must be 'section.metric'")


@dataclass(frozen=True)
class ProtocolSpec:
    """Evaluation parameters shared by the suite's tasks (recorded in every run)."""

    match_threshold_m: float = 1.0
    min_points: int = 5
    sensor_rate_hz: float = 10.0
    range_bins_m: tuple[float, ...] = (0.0, 10.0, 20.0, 30.0, 50.0, 120.0)
    track_statuses: tuple[str, ...] = ("confirmed", "coasting")
    per_range: bool = False
    bootstrap: int = 200

    def __post_init__(self) -> None:
        if self.match_threshold_m <= 0 or self.sensor_rate_hz <= 0:
            raise ValueError("match_threshold_m and sensor_rate_hz must be > 0")
        if list(self.range_bins_m) != sorted(self.range_bins_m) or len(self.range_bins_m) < 2:
            raise ValueError("range_bins_m must be at least two increasing edges")


@dataclass(frozen=True)
class Suite:
    """A frozen benchmark definition (see the module docstring)."""

    suite: str
    version: int
    frozen: str
    description: str
    datasets: dict[str, DatasetSpec]
    tasks: tuple[TaskSpec, ...]
    protocol: ProtocolSpec = field(default_factory=ProtocolSpec)
    methods: tuple[str, ...] = ("*",)
    method_seed: int = 0

    def __post_init__(self) -> None:
        for task in self.tasks:
            for part in (task.train, task.test):
                if part.dataset not in self.datasets:
                    raise ValueError(f"task {task.name} names dataset {part.dataset!r}, which the "
                                     f"suite does not define ({', '.join(self.datasets)})")
        names = [t.name for t in self.tasks]
        if len(set(names)) != len(names):
            raise ValueError("task names must be unique")

    def select_methods(self, registered: list[str], only: list[str] | None = None) -> list[str]:
        """The registered methods the suite ranks (its patterns), restricted to ``only``."""
        chosen = [m for m in registered if any(fnmatch.fnmatchcase(m, p) for p in self.methods)]
        if only:
            unknown = [m for m in only if m not in registered]
            if unknown:
                raise SuiteError(f"unknown method(s) {', '.join(unknown)}; registered: "
                                 f"{', '.join(registered) or 'none'}")
            chosen = [m for m in chosen if m in only] or list(only)
        return chosen


@dataclass(frozen=True)
class LoadedSuite:
    """A suite and where it came from."""

    suite: Suite
    path: Path
    sha256: str
    frozen: bool


def suite_names() -> list[str]:
    if not LEADERBOARDS_DIR.is_dir():
        return []
    return sorted(p.name for p in LEADERBOARDS_DIR.iterdir() if (p / SUITE_FILE).is_file())


def suite_path(name_or_path: str | Path) -> Path:
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or p.is_file():
        return p
    if p.is_dir() and (p / SUITE_FILE).is_file():
        return p / SUITE_FILE
    candidate = LEADERBOARDS_DIR / str(name_or_path) / SUITE_FILE
    if not candidate.is_file():
        raise SuiteError(f"unknown suite {str(name_or_path)!r}; suites: {', '.join(suite_names()) or 'none'}"
                         " (or give a path to a suite.yaml)")
    return candidate


def load_suite(name_or_path: str | Path, allow_unfrozen: bool = False) -> LoadedSuite:
    """Load a suite by name (``leaderboards/<name>/suite.yaml``) or path, checking it is frozen.

    Raises
    ------
    SuiteError
        The file does not parse, or its hash is not the one frozen for its name and version (an
        edited suite), or it is not frozen at all and ``allow_unfrozen`` is false.
    """
    path = suite_path(name_or_path)
    data = path.read_bytes() if path.is_file() else None
    if data is None:
        raise SuiteError(f"{path}: no such suite file")
    digest = hashlib.sha256(data).hexdigest()
    try:
        suite = from_dict(Suite, read_yaml(path), source=str(path))
    except SuiteError:
        raise
    except ConfigError as e:
        raise SuiteError(str(e)) from None
    from .sections import SECTIONS  # numpy and pandas: only once a suite is loaded

    known = [name for name, _, _ in SECTIONS]
    for task in suite.tasks:
        for col in task.columns:
            if col.split(".", 1)[0] not in known:
                raise SuiteError(f"{path}: task {task.name}: column {col!r} names no section of "
                                 f"metrics.json (sections: {', '.join(known)})")
    key = (suite.suite, suite.version)
    frozen = FROZEN.get(key)
    if frozen is not None and frozen != digest:
        raise SuiteError(f"{path}: suite {suite.suite} v{suite.version} was edited after it was frozen "
                         f"(sha256 {digest[:12]}…, frozen {frozen[:12]}…); a change is a new version")
    if frozen is None and not allow_unfrozen:
        raise SuiteError(f"{path}: suite {suite.suite} v{suite.version} is not a frozen suite; pass "
                         "--unfrozen to run a draft")
    return LoadedSuite(suite, path, digest, frozen is not None)
