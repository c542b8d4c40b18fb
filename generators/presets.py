"""Named presets (``presets/*.yaml``) and the resolution of a preset or user YAML into a config.

A preset or user file is a mapping with the :class:`GeneratorConfig` keys, plus ``sensor`` and
``scene`` at the top level, which every group inherits (a group's own ``sensor`` / ``scene`` keys
are merged over them). A user YAML with ``preset: NAME`` overrides that preset key by key; lists
(such as ``groups``) are replaced whole.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING

from skyscan.config import from_dict, merge, parse_yaml, read_yaml
from skyscan.errors import ConfigError

if TYPE_CHECKING:
    from .config import GeneratorConfig


def preset_names() -> list[str]:
    files = resources.files("skyscan.generators").joinpath("presets").iterdir()
    return sorted(f.name[: -len(".yaml")] for f in files if f.name.endswith(".yaml"))


def _preset_doc(name: str) -> dict:
    path = resources.files("skyscan.generators").joinpath("presets", f"{name}.yaml")
    if not path.is_file():
        raise ConfigError(f"unknown preset {name!r}; presets: {', '.join(preset_names())} "
                          "(or give a path to a YAML file)")
    return parse_yaml(path.read_text()) or {}


def _resolve_groups(doc: dict, source: str) -> GeneratorConfig:
    from .config import GeneratorConfig, SceneConfig, SensorConfig  # NumPy: not for the preset list

    doc = dict(doc)
    sensor = doc.pop("sensor", {}) or {}
    scene = doc.pop("scene", {}) or {}
    for key, value in (("sensor", sensor), ("scene", scene)):
        if not isinstance(value, dict):
            raise ConfigError(f"{source}: {key} must be a mapping")
    # type-check the shared blocks once, so that an error names them rather than a group
    from_dict(SensorConfig, sensor, source=source, prefix="sensor")
    from_dict(SceneConfig, scene, source=source, prefix="scene")
    groups = []
    if not isinstance(doc.get("groups") or [], list):
        raise ConfigError(f"{source}: groups must be a list of mappings, not {doc['groups']!r}")
    for i, g in enumerate(doc.get("groups") or []):
        if not isinstance(g, dict):
            raise ConfigError(f"{source}: groups[{i}] must be a mapping")
        g = dict(g)
        for key in ("sensor", "scene"):
            if not isinstance(g.get(key) or {}, dict):
                raise ConfigError(f"{source}: groups[{i}].{key} must be a mapping, not {g[key]!r}")
        g["sensor"] = merge(sensor, g.get("sensor") or {})
        g["scene"] = merge(scene, g.get("scene") or {})
        groups.append(g)
    doc["groups"] = groups
    cfg = from_dict(GeneratorConfig, doc, source=source)
    if not cfg.groups:
        raise ConfigError(f"{source}: no groups of sequences to generate")
    return cfg


def resolve(config: str | Path, seed: int | None = None) -> tuple[GeneratorConfig, str]:
    """A preset name or YAML path -> (the resolved config, the preset's name or "").

    ``seed`` replaces the config's root seed.
    """
    text = str(config)
    if text.endswith((".yaml", ".yml")) or Path(text).is_file():
        doc = read_yaml(Path(text))
        source = text
        preset = doc.pop("preset", None)
        if preset is not None:
            doc = merge(_preset_doc(str(preset)), doc)
    else:
        doc, source, preset = _preset_doc(text), f"preset {text}", text
    if seed is not None:
        doc["seed"] = int(seed)
    return _resolve_groups(doc, source), str(preset or "")
