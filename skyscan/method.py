"""The method protocol: what the registry names, the harness runs and a leaderboard ranks.

A **method** is a named pipeline (segment -> describe -> classify -> track) with scikit-learn's
constructor contract: keyword parameters stored unchanged in ``__init__``, validation in ``fit`` /
``reset``, learned state ending in ``_``, ``fit`` returns ``self``, ``get_params()`` for the run
record. Randomness comes from a ``seed`` parameter, never from global state.

The harness calls, per run::

    method = registry.create(name, **params)
    method.fit(train_frames)          # re-iterable Frames of the training split (may be empty)
    for sequence in test_sequences:
        method.reset()                # a new sequence: forget tracks, keep what fit learned
        for frame in sequence:
            result = method.step(frame)   # online: no look-ahead

Methods see :class:`skyscan.Frame` and return :class:`skyscan.results.FrameResult`; they never see
MCAP files.

A method that tracks says so with the class attribute ``tracker = True`` (optional; default
False). The run records it, and the evaluation then scores tracking on every multi-frame
sequence with drones even where the method started no track (coverage 0, ranked last) instead of
calling tracking "not applicable", as it must for a detector.
"""

from __future__ import annotations

import inspect
from collections.abc import Iterable
from typing import Any, Protocol, runtime_checkable

from .frame import Frame
from .results import FrameResult


@runtime_checkable
class Method(Protocol):
    """The protocol every registered method follows."""

    def get_params(self) -> dict[str, Any]:
        """The constructor's keyword parameters, as given."""

    def fit(self, frames: Iterable[Frame]) -> "Method":
        """Learn from labelled frames (iterable more than once); return ``self``."""

    def reset(self) -> None:
        """Start a new sequence: drop per-sequence state (tracks), keep learned state."""

    def step(self, frame: Frame) -> FrameResult:
        """Process one frame, online."""


class MethodBase:
    """``get_params`` from the constructor's signature, as scikit-learn's ``BaseEstimator`` does.

    Subclasses store every ``__init__`` keyword as an attribute of the same name, unchanged.
    """

    #: whether the method reports tracks (see the module docstring)
    tracker: bool = False

    def get_params(self) -> dict[str, Any]:
        sig = inspect.signature(type(self).__init__)
        return {name: getattr(self, name) for name, p in sig.parameters.items()
                if name != "self" and p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items())
        return f"{type(self).__name__}({args})"
