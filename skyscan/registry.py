"""The method registry: names to factories, in-tree and from pip-installed plugins.

A plugin distribution declares its methods in the entry-point group ``skyscan.methods``::

    [project.entry-points."skyscan.methods"]
    my-method = "my_package.pipeline:MyMethod"

skyscan's own methods are declared the same way in its ``pyproject.toml``. A name registered from
two different places is an error that names both.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from importlib import metadata
from typing import Any

from .errors import RegistryError

ENTRY_POINT_GROUP = "skyscan.methods"


@dataclass(frozen=True)
class Registration:
    """One registered name: what builds it and where it came from."""

    name: str
    factory: Callable[..., Any]
    source: str


def _describe(factory: Callable[..., Any]) -> str:
    return f"{getattr(factory, '__module__', '?')}.{getattr(factory, '__qualname__', repr(factory))}"


class Registry:
    """Names to factories for one entry-point group.

    Parameters
    ----------
    group : str
        The entry-point group searched by :meth:`load_entry_points`.
    """

    def __init__(self, group: str = ENTRY_POINT_GROUP):
        self.group = group
        self._entries: dict[str, Registration] = {}
        self._loaded = False

    def register(self, name: str, factory: Callable[..., Any], *, source: str | None = None) -> None:
        """Register ``factory`` under ``name``; a second, different registration is an error."""
        if not name or not isinstance(name, str):
            raise RegistryError(f"a method name must be a non-empty string, got {name!r}")
        source = source or _describe(factory)
        old = self._entries.get(name)
        if old is not None:
            if old.factory is factory:
                return
            raise RegistryError(f"method {name!r} is registered twice: by {old.source} and by {source}")
        self._entries[name] = Registration(name, factory, source)

    def load_entry_points(self, entry_points: Any = None) -> None:
        """Register every entry point of :attr:`group` (once; pass ``entry_points`` to inject)."""
        if entry_points is None:
            if self._loaded:
                return
            entry_points = metadata.entry_points(group=self.group)
            self._loaded = True
        for ep in entry_points:
            dist = getattr(ep, "dist", None)
            where = f" in {dist.name} {dist.version}" if dist is not None else ""
            source = f"entry point '{ep.name} = {ep.value}'{where}"
            try:
                factory = ep.load()
            except Exception as e:  # a broken plugin must not hide the others' names
                raise RegistryError(f"{source} failed to load: {type(e).__name__}: {e}") from e
            self.register(ep.name, factory, source=source)

    def get(self, name: str) -> Registration:
        self.load_entry_points()
        try:
            return self._entries[name]
        except KeyError:
            known = ", ".join(sorted(self._entries)) or "none"
            raise RegistryError(f"unknown method {name!r}; registered: {known}") from None

    def create(self, name: str, **params: Any) -> Any:
        """Build the method ``name`` with keyword parameters."""
        return self.get(name).factory(**params)

    def names(self) -> list[str]:
        self.load_entry_points()
        return sorted(self._entries)

    def registrations(self) -> list[Registration]:
        self.load_entry_points()
        return [self._entries[n] for n in sorted(self._entries)]


#: The process-wide registry of methods.
methods = Registry(ENTRY_POINT_GROUP)
