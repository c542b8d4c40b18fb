"""The method registry: names to factories, in-tree and from pip-installed plugins.

A plugin distribution declares its methods in the entry-point group ``skyscan.methods``::

    [project.entry-points."skyscan.methods"]
    my-method = "my_package.pipeline:MyMethod"

skyscan's own methods are declared the same way in its ``pyproject.toml``. A name registered from
two different places is an error that names both.

A broken plugin does not hide the others: an entry point that fails to load (or whose name clashes
with another registration) is kept aside by name with its error, every other one still loads, and
asking for the broken name raises that error (:meth:`Registry.problems` lists them all; ``skyscan
methods`` prints them).
"""

from __future__ import annotations

import inspect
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
        self._broken: dict[str, str] = {}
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
        """Register every entry point of :attr:`group` (once; pass ``entry_points`` to inject).

        One that fails to import, or clashes with a name registered elsewhere, is recorded in
        :meth:`problems` under its name; the others load regardless.
        """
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
            except Exception as e:  # a broken plugin must not hide the others: report it by name
                self._broken[ep.name] = f"method {ep.name!r}: {source} failed to load: " \
                                        f"{type(e).__name__}: {e}"
                continue
            try:
                self.register(ep.name, factory, source=source)
            except RegistryError as e:
                self._broken[ep.name] = str(e)

    def problems(self) -> dict[str, str]:
        """Name -> error of every entry point that could not be registered."""
        self.load_entry_points()
        return dict(self._broken)

    def get(self, name: str) -> Registration:
        self.load_entry_points()
        if name in self._broken:
            raise RegistryError(self._broken[name])
        try:
            return self._entries[name]
        except KeyError:
            known = ", ".join(sorted(self._entries)) or "none"
            broken = f"; broken: {', '.join(sorted(self._broken))}" if self._broken else ""
            raise RegistryError(f"unknown method {name!r}; registered: {known}{broken}") from None

    def create(self, name: str, **params: Any) -> Any:
        """Build the method ``name`` with keyword parameters; one it does not take is a
        :class:`RegistryError` listing the ones it does."""
        factory = self.get(name).factory
        try:
            accepted = inspect.signature(factory).parameters
        except (TypeError, ValueError):  # no signature to read: the call decides
            accepted = {}
        if accepted and not any(p.kind is p.VAR_KEYWORD for p in accepted.values()):
            unknown = sorted(set(params) - set(accepted))
            if unknown:
                raise RegistryError(f"{name}: no parameter {', '.join(map(repr, unknown))}; it takes "
                                    f"{', '.join(k for k in accepted if k != 'self') or 'none'}")
        return factory(**params)

    def names(self) -> list[str]:
        """The names that can be created (a broken one is in :meth:`problems` instead)."""
        self.load_entry_points()
        return sorted(n for n in self._entries if n not in self._broken)

    def registrations(self) -> list[Registration]:
        return [self._entries[n] for n in self.names()]


#: The process-wide registry of methods.
methods = Registry(ENTRY_POINT_GROUP)
