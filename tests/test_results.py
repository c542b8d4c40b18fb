"""The method output contract rejects malformed results with a message naming the field."""

import numpy as np
import pytest

from skyscan.method import MethodBase
from skyscan.results import Detections, FrameResult, TrackState


def _dets(m):
    return Detections(center=np.zeros((m, 3), np.float32), extent=np.ones((m, 3), np.float32),
                      num_points=np.full(m, 5, np.int32), score=np.linspace(0, 1, m, dtype=np.float32))


def test_detections_check_dtype_and_rows():
    assert len(_dets(3)) == 3
    with pytest.raises(TypeError, match="Detections.score"):
        Detections(np.zeros((2, 3), np.float32), np.zeros((2, 3), np.float32),
                   np.zeros(2, np.int32), np.zeros(2, np.float64))
    with pytest.raises(ValueError, match="Detections.extent has 1 rows"):
        Detections(np.zeros((2, 3), np.float32), np.zeros((1, 3), np.float32),
                   np.zeros(2, np.int32), np.zeros(2, np.float32))


def test_frame_result_clusters_must_index_detections():
    FrameResult(0, np.array([-1, 0, 1, 1], np.int32), _dets(2))
    with pytest.raises(ValueError, match="names cluster 2"):
        FrameResult(0, np.array([0, 2], np.int32), _dets(2))
    with pytest.raises(TypeError, match="int32"):
        FrameResult(0, np.array([0, 1], np.int64), _dets(2))


def test_track_state_checks():
    ok = dict(track_id=1, position=np.zeros(3), velocity=np.zeros(3), covariance=np.eye(6),
              status="confirmed", score=0.9)
    TrackState(**ok)
    with pytest.raises(ValueError, match="track_id"):
        TrackState(**{**ok, "track_id": 0})
    with pytest.raises(ValueError, match="status"):
        TrackState(**{**ok, "status": "lost"})
    with pytest.raises(ValueError, match="covariance"):
        TrackState(**{**ok, "covariance": np.eye(3)})


def test_get_params_returns_constructor_arguments_unchanged():
    class M(MethodBase):
        def __init__(self, radius=0.5, *, seed=0):
            self.radius = radius
            self.seed = seed

    assert M(radius=2.0, seed=7).get_params() == {"radius": 2.0, "seed": 7}
    assert repr(M()) == "M(radius=0.5, seed=0)"
