"""Typed, frozen configs from YAML.

A config is a tree of frozen dataclasses with defaults in code. :func:`from_dict` builds one from a
mapping and rejects unknown and mistyped keys with an error that names the key path and the file;
:func:`to_dict` gives back the plain mapping that is saved as the resolved config.

Meaning is checked too, when a config is loaded: every float must be finite, and a dataclass may
declare what each field may hold with :func:`register_checks` (ranges ordered, sizes positive,
probabilities in [0, 1], names safe as file names ...), so that a mistake never becomes a silently
empty or wrong dataset.

Supported field types: ``bool``, ``int``, ``float`` (an int is accepted), ``str``, ``Literal[...]``,
``X | None``, ``tuple[X, ...]``, fixed ``tuple[X, Y]``, ``dict[str, X]`` and nested dataclasses.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import re
import types
import typing
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, Literal, TypeVar, Union

import yaml

from .errors import ConfigError

T = TypeVar("T")


def _name(tp: Any) -> str:
    return getattr(tp, "__name__", None) or str(tp).replace("typing.", "")


def _coerce(tp: Any, value: Any, key: str, source: str) -> Any:
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if tp is Any:
        return value
    if dataclasses.is_dataclass(tp):
        return from_dict(tp, value, source=source, prefix=key)
    if origin in (Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in (a for a in args if a is not type(None)):
            try:
                return _coerce(arg, value, key, source)
            except ConfigError as e:
                errors.append(str(e))
        raise ConfigError(errors[0] if len(errors) == 1 else
                          f"{source}: {key} must be {' or '.join(_name(a) for a in args)}, got {value!r}")
    if origin is Literal:
        if value not in args:
            raise ConfigError(f"{source}: {key} must be one of {', '.join(map(repr, args))}, got {value!r}")
        return value
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{source}: {key} must be a list, got {type(value).__name__} {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(args[0], v, f"{key}[{i}]", source) for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(f"{source}: {key} must have {len(args)} items, got {len(value)}")
        return tuple(_coerce(a, v, f"{key}[{i}]", source) for i, (a, v) in enumerate(zip(args, value)))
    if origin is dict:
        if not isinstance(value, Mapping):
            raise ConfigError(f"{source}: {key} must be a mapping, got {type(value).__name__}")
        return {str(k): _coerce(args[1], v, f"{key}.{k}", source) for k, v in value.items()}
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{source}: {key} must be true or false, got {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{source}: {key} must be an integer, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{source}: {key} must be a number, got {value!r}")
        if not math.isfinite(value):
            raise ConfigError(f"{source}: {key} must be a finite number, got {value!r}")
        return float(value) + 0.0  # -0.0 is 0.0 (NumPy refuses a scale of -0.0: "scale < 0")
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{source}: {key} must be a string, got {value!r}")
        return value
    raise TypeError(f"config field {key} has an unsupported type {tp!r}")


def from_dict(cls: type[T], data: Any, *, source: str = "<config>", prefix: str = "") -> T:
    """Build the dataclass ``cls`` from a mapping, checking every key and type.

    Parameters
    ----------
    cls : dataclass type
    data : mapping
        Keys are field names; missing keys take the field's default.
    source : str
        The file (or other origin) named in errors.
    prefix : str
        Key path of ``data`` inside the whole config, for error messages.
    """
    where = prefix or "the top level"
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise ConfigError(f"{source}: {where} must be a mapping, got {type(data).__name__} {data!r}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = [k for k in data if k not in fields]
    if unknown:
        k = unknown[0]
        full = f"{prefix}.{k}" if prefix else str(k)
        raise ConfigError(f"{source}: unknown key {full!r} (known at {where}: {', '.join(fields)})")
    kwargs = {}
    rules, whole = _CHECKS.get(cls, ({}, ()))
    for name, f in fields.items():
        full = f"{prefix}.{name}" if prefix else name
        if name in data:
            kwargs[name] = _coerce(hints[name], data[name], full, source)
            problem = rules[name](kwargs[name]) if name in rules else None
            if problem:
                raise ConfigError(f"{source}: {full} {problem}, got {_show(data[name])}")
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise ConfigError(f"{source}: missing required key {full!r}")
    try:
        obj = cls(**kwargs)
    except (ValueError, TypeError) as e:  # a dataclass's own __post_init__ check
        raise ConfigError(f"{source}: {where}: {e}") from None
    for check in whole:
        found = check(obj)
        if found:
            name, problem = found
            full = f"{prefix}.{name}" if prefix else name
            raise ConfigError(f"{source}: {full} {problem}")
    return obj


# ---- checks of meaning --------------------------------------------------------------------------

#: A field check: the coerced value -> None, or the problem ("must be > 0").
Check = Callable[[Any], "str | None"]
#: A check of a whole dataclass: the object -> None, or (field name, problem with the values).
WholeCheck = Callable[[Any], "tuple[str, str] | None"]

_CHECKS: dict[type, tuple[dict[str, Check], tuple[WholeCheck, ...]]] = {}


def register_checks(cls: type, *whole: WholeCheck, **fields: Check) -> None:
    """Declare what the fields of the config dataclass ``cls`` may hold.

    :func:`from_dict` applies ``fields[name]`` to every value given for ``name`` and then each of
    ``whole`` to the built object, and raises a :class:`ConfigError` naming the file, the key path,
    the rule and the value. Defaults in code are not checked (they are the code's own business).
    Registering again adds to, and replaces per field, what was registered before.
    """
    unknown = [n for n in fields if n not in {f.name for f in dataclasses.fields(cls)}]
    if unknown:
        raise TypeError(f"{cls.__name__} has no field(s) {', '.join(unknown)}")
    old_fields, old_whole = _CHECKS.get(cls, ({}, ()))
    _CHECKS[cls] = ({**old_fields, **fields}, old_whole + whole)


def _show(value: Any) -> str:
    return repr(list(value)) if isinstance(value, tuple) else repr(value)


def at_least(bound: float) -> Check:
    """A number >= ``bound``."""
    return lambda v: None if v >= bound else f"must be >= {bound:g}"


def positive(v: Any) -> str | None:
    """A number > 0."""
    return None if v > 0 else "must be > 0"


def between(lo: float, hi: float) -> Check:
    """A number in [lo, hi]."""
    return lambda v: None if lo <= v <= hi else f"must be in [{lo:g}, {hi:g}]"


#: A probability or a fraction: in [0, 1].
probability = between(0.0, 1.0)


def ordered(each: Check = lambda v: None) -> Check:
    """An inclusive (min, max) range: both ends pass ``each``, and min <= max."""
    def check(v):
        for end in v:
            problem = each(end)
            if problem:
                return f"(a [min, max] range) {problem} at both ends"
        return None if v[0] <= v[1] else "must be a [min, max] range with min <= max"
    return check


def optional(check: Check) -> Check:
    """None, or a value that passes ``check``."""
    return lambda v: None if v is None else check(v)


def members_of(allowed: tuple[str, ...]) -> Check:
    """A non-empty list whose every item is one of ``allowed``."""
    def check(v):
        bad = [x for x in v if x not in allowed]
        if bad or not v:
            return f"must be a non-empty list of {', '.join(map(repr, allowed))}"
        return None
    return check


_SAFE_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")


def safe_name(v: str) -> str | None:
    """A name usable in file names everywhere: letters, digits, '_', '.', '-', 1-64 of them,
    not starting with '.', '_' or '-'."""
    if _SAFE_NAME.fullmatch(v) and not v.endswith("."):
        return None
    return ("must be 1-64 letters, digits, '_', '.' or '-', starting with a letter or digit (it "
            "becomes part of file names)")


def to_dict(obj: Any) -> Any:
    """The plain (YAML-safe) form of a config: dataclasses to dicts, tuples to lists."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, (list, tuple)):
        return [to_dict(v) for v in obj]
    if isinstance(obj, dict):
        return {k: to_dict(v) for k, v in obj.items()}
    return obj


def merge(base: Mapping, override: Mapping) -> dict:
    """Deep-merge ``override`` into ``base``: mappings merge key by key, anything else replaces."""
    out = dict(base)
    for k, v in override.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = merge(out[k], v)
        else:
            out[k] = v
    return out


class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader, reading ``1e-3`` and ``2E3`` as the floats YAML 1.2 makes them (PyYAML
    follows YAML 1.1, whose floats need a dot, so ``1e-3`` was the string '1e-3')."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."))


def parse_yaml(text: str) -> Any:
    """``text`` as YAML with :class:`_Loader` (safe; exponent floats as numbers)."""
    return yaml.load(text, Loader=_Loader)  # noqa: S506 (a SafeLoader subclass)


def read_yaml(path: Path) -> dict:
    """A YAML file's top-level mapping; :class:`ConfigError` names the file on any problem."""
    path = Path(path)
    try:
        doc = parse_yaml(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such config file") from None
    except (yaml.YAMLError, UnicodeDecodeError) as e:
        raise ConfigError(f"{path}: not valid YAML ({' '.join(str(e).split())})") from None
    if doc is None:
        return {}
    if not isinstance(doc, dict):
        raise ConfigError(f"{path}: expected a mapping at the top level, got {type(doc).__name__}")
    return doc


def load_yaml(cls: type[T], path: Path) -> T:
    """Load ``path`` into the config dataclass ``cls``."""
    return from_dict(cls, read_yaml(path), source=str(path))


def dump_yaml(obj: Any) -> str:
    """The resolved config as YAML text (stable key order, as declared)."""
    return yaml.safe_dump(to_dict(obj), sort_keys=False)


def config_sha256(obj: Any) -> str:
    """sha256 of :func:`dump_yaml`, recorded in every file written from the config."""
    return hashlib.sha256(dump_yaml(obj).encode()).hexdigest()
