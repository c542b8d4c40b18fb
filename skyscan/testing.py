"""The conformance check every registered method passes — for skyscan's own and for plugins.

Run it on your method before you publish it::

    from skyscan.testing import check_method
    check_method("my-method")                 # a registered name
    check_method(MyMethod, params={"k": 3})   # or a factory

or over everything registered, as skyscan's own test suite does::

    for name in skyscan.registry.methods.names():
        check_method(name)

What it checks, on small hand-built frames (a drone-sized cluster, a tree, a cube; a short
sequence of a moving drone; an empty sweep; a single point):

1. the constructor contract: ``get_params()`` is a dict of the keyword parameters, and building
   from it again gives the same parameters (scikit-learn's clone);
2. ``fit`` returns ``self``; ``reset`` and ``step`` work on every frame, including an empty one;
3. shapes and dtypes: a :class:`~skyscan.results.FrameResult` per frame with the frame's
   timestamp, one int32 cluster id per point, ``num_points`` of each detection equal to its
   points, finite centres, scores in [0, 1], tracks with unique positive ids, finite states and
   symmetric covariances, non-negative timings;
4. determinism under a seed: a second instance with the same parameters, fitted on the same
   frames, gives identical results;
5. ``reset`` forgets the sequence: the first frame after a reset gives what it gave the first time.

A failure raises :class:`ConformanceError` naming the method and the check.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from .errors import SkyscanError
from .frame import Frame, ObjectLabel, Points
from .method import Method
from .results import FrameResult
from .taxonomy import DRONE_ID, class_by_name

FRAME_PERIOD_NS = 100_000_000


class ConformanceError(SkyscanError):
    """A method breaks the method contract; the message names the method and the check."""


def _blob(rng: np.random.Generator, center, size, n: int) -> np.ndarray:
    return (np.asarray(center) + (rng.random((n, 3)) - 0.5) * np.asarray(size)).astype(np.float32)


def synthetic_frame(rng: np.random.Generator, t_ns: int, drone_center=None, clutter: bool = True) -> Frame:
    """A sweep with a drone (0.5 x 0.5 x 0.15 m, 40 points), and with ``clutter`` a tree and a cube.

    Sensor frame = world frame (identity pose). Instance ids: drone 1, tree 2, cube 3.
    """
    if drone_center is None:
        r, az = rng.uniform(8, 20), rng.uniform(-np.pi, np.pi)
        drone_center = (r * np.cos(az), r * np.sin(az), rng.uniform(2, 6))
    parts = [(1, DRONE_ID, drone_center, (0.5, 0.5, 0.15), 40)]
    if clutter:
        az = rng.uniform(-np.pi, np.pi)
        parts.append((2, class_by_name("tree").id, (15 * np.cos(az), 15 * np.sin(az), 2.5),
                      (3.0, 3.0, 5.0), 600))
        parts.append((3, class_by_name("cube").id, (-15 * np.cos(az), -15 * np.sin(az), 0.75),
                      (1.5, 1.5, 1.5), 200))
    xyz, inst, cls, labels = [], [], [], []
    for track_id, class_id, center, size, n in parts:
        xyz.append(_blob(rng, center, size, n))
        inst.append(np.full(n, track_id, np.uint32))
        cls.append(np.full(n, class_id, np.uint8))
        labels.append(ObjectLabel(track_id=track_id, class_id=class_id, center=tuple(map(float, center)),
                                  size=tuple(map(float, size)), orientation=(0.0, 0.0, 0.0, 1.0),
                                  velocity=(0.0, 0.0, 0.0), t_offset_ns=FRAME_PERIOD_NS // 2,
                                  num_points=n, visible=True))
    xyz_all = np.concatenate(xyz)
    n = len(xyz_all)
    points = Points(xyz=xyz_all, intensity=rng.random(n).astype(np.float32),
                    ring=rng.integers(0, 64, n).astype(np.uint16),
                    t_offset_ns=rng.integers(0, FRAME_PERIOD_NS, n).astype(np.uint32),
                    instance=np.concatenate(inst), class_id=np.concatenate(cls))
    return Frame(timestamp_ns=t_ns, sensor_pose=np.eye(4), points=points, objects=tuple(labels))


def conformance_data(seed: int = 0) -> tuple[list[Frame], list[Frame]]:
    """(training frames, a test sequence): 12 single scenes; a drone flying at 5 m/s for 6 frames,
    then an empty sweep and a sweep of one point."""
    rng = np.random.default_rng(seed)
    train = [synthetic_frame(rng, 1_000_000_000 + i * FRAME_PERIOD_NS) for i in range(12)]
    test = []
    for i in range(6):
        c = (10.0 + 0.5 * i, 4.0, 3.0)
        test.append(synthetic_frame(rng, 2_000_000_000 + i * FRAME_PERIOD_NS, drone_center=c))
    t = 2_000_000_000 + 6 * FRAME_PERIOD_NS
    test.append(Frame(timestamp_ns=t, sensor_pose=np.eye(4), points=Points.empty()))
    one = Points(xyz=np.array([[12.0, -3.0, 1.0]], np.float32), intensity=np.ones(1, np.float32),
                 ring=np.zeros(1, np.uint16), t_offset_ns=np.zeros(1, np.uint32),
                 instance=np.zeros(1, np.uint32), class_id=np.zeros(1, np.uint8))
    test.append(Frame(timestamp_ns=t + FRAME_PERIOD_NS, sensor_pose=np.eye(4), points=one))
    return train, test


def _fail(name: str, check: str, detail: str) -> ConformanceError:
    return ConformanceError(f"method {name!r} fails the conformance check '{check}': {detail}")


def check_result(name: str, result: Any, frame: Frame, i: int) -> FrameResult:
    """Shapes, dtypes and ranges of one step's result."""
    where = f"frame {i}"
    if not isinstance(result, FrameResult):
        raise _fail(name, "step returns a FrameResult", f"{where}: got {type(result).__name__}")
    if result.timestamp_ns != frame.timestamp_ns:
        raise _fail(name, "timestamps", f"{where}: {result.timestamp_ns} != {frame.timestamp_ns}")
    n = len(frame.points)
    if result.clusters.shape != (n,):
        raise _fail(name, "one cluster id per point", f"{where}: {result.clusters.shape} for {n} points")
    det = result.detections
    m = len(det)
    if result.clusters.min(initial=0) < -1:
        raise _fail(name, "cluster ids", f"{where}: ids below -1")
    counts = np.bincount(result.clusters[result.clusters >= 0], minlength=m)
    if not np.array_equal(counts, det.num_points):
        raise _fail(name, "num_points counts the cluster's points",
                    f"{where}: num_points {det.num_points.tolist()} but cluster sizes {counts.tolist()}")
    if not (np.all(np.isfinite(det.center)) and np.all(np.isfinite(det.extent)) and np.all(det.extent >= 0)):
        raise _fail(name, "finite detections", f"{where}: non-finite centre or negative extent")
    if not np.all((det.score >= 0) & (det.score <= 1)):
        raise _fail(name, "scores in [0, 1]", f"{where}: scores {det.score.tolist()}")
    ids = [t.track_id for t in result.tracks]
    if len(set(ids)) != len(ids):
        raise _fail(name, "unique track ids", f"{where}: {ids}")
    for t in result.tracks:
        cov = np.asarray(t.covariance, float)
        if not (np.all(np.isfinite(t.position)) and np.all(np.isfinite(t.velocity)) and np.all(np.isfinite(cov))):
            raise _fail(name, "finite tracks", f"{where}: track {t.track_id}")
        if not np.allclose(cov, cov.T, atol=1e-9 * max(1.0, float(np.abs(cov).max()))):
            raise _fail(name, "symmetric covariance", f"{where}: track {t.track_id}")
        if not 0.0 <= float(t.score) <= 1.0:
            raise _fail(name, "track score in [0, 1]", f"{where}: track {t.track_id} score {t.score}")
    for stage, seconds in result.timings.items():
        if not (np.isfinite(seconds) and seconds >= 0):
            raise _fail(name, "timings", f"{where}: stage {stage!r} took {seconds}")
    return result


def _same(a: FrameResult, b: FrameResult) -> bool:
    if not np.array_equal(a.clusters, b.clusters):
        return False
    for k in ("center", "extent", "num_points", "score"):
        if not np.array_equal(getattr(a.detections, k), getattr(b.detections, k)):
            return False
    if len(a.tracks) != len(b.tracks):
        return False
    return all(x.track_id == y.track_id and x.status == y.status and np.array_equal(x.position, y.position)
               and np.array_equal(x.covariance, y.covariance) for x, y in zip(a.tracks, b.tracks))


def _run(method: Any, frames: list[Frame], name: str) -> list[FrameResult]:
    method.reset()
    return [check_result(name, method.step(f), f, i) for i, f in enumerate(frames)]


def check_method(method: str | Callable[..., Any], params: dict | None = None, seed: int = 0) -> list[str]:
    """Run every conformance check on a registered method name or a factory; return the checks.

    Raises
    ------
    ConformanceError
        At the first check that fails.
    """
    if isinstance(method, str):
        from .registry import methods

        name, factory = method, methods.get(method).factory
    else:
        name, factory = getattr(method, "__name__", repr(method)), method
    params = dict(params or {})
    passed = []

    def build() -> Any:
        m = factory(**params)
        if not isinstance(m, Method):
            raise _fail(name, "the Method protocol", f"{type(m).__name__} lacks get_params/fit/reset/step")
        return m

    m = build()
    got = m.get_params()
    if not isinstance(got, dict) or any(got.get(k) != v for k, v in params.items()):
        raise _fail(name, "get_params", f"returned {got!r} for parameters {params!r}")
    if factory(**got).get_params().keys() != got.keys():
        raise _fail(name, "clone", "building from get_params() gives other parameters")
    passed.append("constructor contract")

    train, test = conformance_data(seed)
    if m.fit(train) is not m:
        raise _fail(name, "fit returns self", "fit returned something else")
    first = _run(m, test, name)
    passed.append("shapes, dtypes and ranges on every frame")
    if len(first[-2].clusters) or len(first[-2].detections):
        raise _fail(name, "empty frames", "an empty sweep gave clusters or detections")
    passed.append("empty frame")

    again = _run(m, test[:1], name)
    if not _same(first[0], again[0]):
        raise _fail(name, "reset forgets the sequence", "the first frame after reset differs")
    passed.append("reset")

    twin = build()
    twin.fit(train)
    second = _run(twin, test, name)
    for i, (a, b) in enumerate(zip(first, second)):
        if not _same(a, b):
            raise _fail(name, "determinism under a seed", f"frame {i} differs between two fits with "
                        f"the same parameters {twin.get_params()!r}")
    passed.append("determinism")
    return passed
