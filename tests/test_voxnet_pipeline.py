"""VoxNet and the rbnn-voxnet pipeline: architecture, determinism, checkpoints, the stages, registry."""

from __future__ import annotations

import re

import numpy as np
import pytest
import torch

from skyscan.frame import Frame, Points
from skyscan.registry import methods
from skyscan.results import FrameResult
from skyscan.errors import SkyscanError
from skyscan.methods.pipelines import RbnnPointNet, RbnnVoxNet
from skyscan.methods.samples import ClusterBatch, label_clusters
from skyscan.methods.voxnet import ClassifierError, VoxNet, VoxNetClassifier


def test_voxnet_has_the_published_parameter_count():
    assert sum(p.numel() for p in VoxNet(32, 2).parameters()) == 916_834
    assert VoxNet(32)(torch.zeros(3, 1, 32, 32, 32)).shape == (3, 2)


def _toy_grids(n: int = 48, size: int = 16, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Flat plates (label 1) versus tall columns (label 0), at random positions."""
    rng = np.random.default_rng(seed)
    X = np.zeros((n, size, size, size), np.float32)
    y = np.arange(n) % 2
    for i in range(n):
        a, b = rng.integers(3, size - 7, 2)
        if y[i]:
            X[i, a:a + 5, b:b + 5, size // 2] = 1
        else:
            X[i, a:a + 2, b:b + 2, 2:size - 2] = 1
    return X, y


def test_training_is_seeded_deterministic_and_learns():
    X, y = _toy_grids()
    kw = dict(epochs=6, batch_size=8, lr=3e-3, negatives_per_positive=0, seed=3, threads=1)
    a = VoxNetClassifier(**kw).fit(X, y)
    b = VoxNetClassifier(**kw).fit(X, y)
    pa, pb = a.predict_proba(X), b.predict_proba(X)
    np.testing.assert_array_equal(pa, pb)
    assert a.loss_history_ == b.loss_history_
    assert a.loss_history_[-1] < a.loss_history_[0]
    Xt, yt = _toy_grids(seed=9)
    from sklearn.metrics import roc_auc_score

    assert roc_auc_score(yt, a.predict_proba(Xt)[:, 1]) > 0.9
    c = VoxNetClassifier(**{**kw, "seed": 4}).fit(X, y)
    assert not np.array_equal(c.predict_proba(X), pa)


def test_fitting_leaves_global_torch_state_alone():
    X, y = _toy_grids(16)
    torch.manual_seed(123)
    want = torch.rand(3)
    torch.manual_seed(123)
    threads = torch.get_num_threads()
    VoxNetClassifier(epochs=1, batch_size=8, negatives_per_positive=0, threads=1, min_steps=0).fit(X, y)
    np.testing.assert_array_equal(torch.rand(3).numpy(), want.numpy())
    assert torch.get_num_threads() == threads and not torch.are_deterministic_algorithms_enabled()


def test_checkpoint_round_trip_with_weights_only(tmp_path):
    X, y = _toy_grids(16)
    clf = VoxNetClassifier(epochs=1, batch_size=8, negatives_per_positive=0, seed=1, threads=1,
                           min_steps=0).fit(X, y)
    path = tmp_path / "v.pt"
    clf.save(path, extra={"note": "x"})
    back = VoxNetClassifier.load(path)
    assert back.get_params() == clf.get_params()
    np.testing.assert_array_equal(back.predict_proba(X), clf.predict_proba(X))
    assert VoxNetClassifier.read_extra(path) == {"note": "x"}
    # torch's file has no checksum: one flipped bit in a weight loaded as another detector
    data = path.read_bytes()
    weights = clf.net_.state_dict()["head.1.weight"].numpy().tobytes()
    at = data.index(weights) + len(weights) // 2
    (tmp_path / "flipped.pt").write_bytes(data[:at] + bytes([data[at] ^ 1]) + data[at + 1:])
    with pytest.raises(ClassifierError, match=r"flipped.pt: damaged: its weights or parameters do not match"):
        VoxNetClassifier.load(tmp_path / "flipped.pt")
    (tmp_path / "bad.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(ClassifierError, match="bad.pt"):
        VoxNetClassifier.load(tmp_path / "bad.pt")
    with pytest.raises(ClassifierError, match="before fit"):
        VoxNetClassifier().predict_proba(X)


def test_bad_labels_raise():
    X, _ = _toy_grids(8)
    with pytest.raises(ClassifierError, match="both classes"):
        VoxNetClassifier().fit(X, np.zeros(8))
    with pytest.raises(ClassifierError, match="labels"):
        VoxNetClassifier().fit(X, np.zeros(7))


def _frame(xyz: np.ndarray, instance: np.ndarray, class_id: np.ndarray) -> Frame:
    n = len(xyz)
    pts = Points(xyz.astype(np.float32), np.zeros(n, np.float32), np.zeros(n, np.uint16), np.zeros(n, np.uint32),
                 instance.astype(np.uint32), class_id.astype(np.uint8))
    return Frame(0, np.eye(4), pts)


def _scene(rng: np.random.Generator) -> Frame:
    """A flat drone-like plate (class 1) and a tree-like column (class 2), 10-20 m away."""
    plate = rng.uniform([-0.3, -0.3, -0.05], [0.3, 0.3, 0.05], (40, 3)) + [rng.uniform(10, 20), 0, 0]
    column = rng.uniform([-0.2, -0.2, -1.5], [0.2, 0.2, 1.5], (60, 3)) + [0, rng.uniform(10, 20), 0]
    xyz = np.concatenate([plate, column])
    return _frame(xyz, np.repeat([1, 2], [40, 60]), np.repeat([1, 2], [40, 60]))


def test_pipeline_stages_fit_and_step():
    rng = np.random.default_rng(0)
    frames = [_scene(rng) for _ in range(12)]
    det = RbnnVoxNet(radius=0.5, min_size=3, grid=16, voxel_m=0.2, epochs=5, batch_size=8, lr=3e-3,
                     negatives_per_positive=0, threads=1)
    det.fit(frames)
    test = _scene(np.random.default_rng(5))
    clusters = det.segment(test)
    np.testing.assert_array_equal(clusters, np.repeat([0, 1], [40, 60]))
    batch = det.clusters(test, clusters)
    assert det.describe(batch).shape == (2, 16, 16, 16)
    res = det.step(test)
    assert isinstance(res, FrameResult) and set(res.timings) == {"segment", "describe", "classify"}
    assert res.detections.score[0] > res.detections.score[1]
    np.testing.assert_allclose(res.detections.num_points, [40, 60])
    empty = det.step(_frame(np.zeros((0, 3)), np.zeros(0), np.zeros(0)))
    assert len(empty.detections) == 0 and empty.clusters.shape == (0,)


def test_pipeline_checkpoint_and_registry(tmp_path):
    rng = np.random.default_rng(1)
    frames = [_scene(rng) for _ in range(4)]
    det = methods.create("rbnn-voxnet", radius=0.5, grid=16, epochs=1, negatives_per_positive=0, threads=1,
                          min_steps=0)
    assert isinstance(det, RbnnVoxNet) and det.get_params()["radius"] == 0.5
    det.fit(frames)
    det.save(tmp_path / "d.pt")
    back = RbnnVoxNet.from_checkpoint(tmp_path / "d.pt")
    assert back.get_params() == det.get_params()
    np.testing.assert_array_equal(back.step(frames[0]).detections.score, det.step(frames[0]).detections.score)
    with pytest.raises(ClassifierError, match="both classes"):
        RbnnVoxNet(radius=0.5).fit([_frame(np.zeros((5, 3)), np.zeros(5), np.zeros(5))])


def test_cluster_batch_and_majority_labels_by_hand():
    xyz = np.array([[0, 0, 0], [2, 0, 0], [1, 1, 1], [9, 9, 9], [4, 0, 0]], float)
    clusters = np.array([0, 0, 1, -1, 0])
    b = ClusterBatch.from_labels(xyz, clusters)
    np.testing.assert_allclose(b.center, [[2, 0, 0], [1, 1, 1]])
    np.testing.assert_allclose(b.extent, [[4, 0, 0], [0, 0, 0]])
    np.testing.assert_allclose(b.range, [2, np.sqrt(3)], rtol=1e-6)
    np.testing.assert_array_equal(b.num_points, [3, 1])
    sub = b.subset(np.array([1, 0]))
    np.testing.assert_array_equal(sub.owner, [0, 1, 1, 1])
    lab = label_clusters(clusters, np.array([5, 5, 0, 7, 6]), np.array([1, 1, 0, 2, 3]))
    np.testing.assert_array_equal(lab.instance, [5, 0])
    np.testing.assert_array_equal(lab.class_id, [1, 0])
    np.testing.assert_allclose(lab.purity, [2 / 3, 1.0])
    np.testing.assert_array_equal(lab.is_drone, [True, False])


def test_majority_labels_against_a_count_per_cluster():
    """Random frames (ids up to 2^32 - 1, ties, clusters with no points): each cluster's majority
    instance (the lowest id on a tie), its class and purity, from a Counter per cluster."""
    from collections import Counter

    rng = np.random.default_rng(5)
    for _ in range(300):
        n = int(rng.integers(1, 150))
        ids = rng.choice(np.array([0, 3, 8, 40000, 2**32 - 1], np.uint32), size=int(rng.integers(1, 6)),
                         replace=False)
        inst = rng.choice(ids, n)
        cls = np.where(inst > 0, inst % 3 + 1, 0).astype(np.uint8)
        clusters = rng.integers(-1, int(rng.integers(1, 8)), n)
        lab = label_clusters(clusters, inst, cls)
        for c in range(int(clusters.max(initial=-1)) + 1):
            counts = Counter(inst[clusters == c].tolist())
            if not counts:
                assert (lab.instance[c], lab.class_id[c], lab.purity[c]) == (0, 0, 0)
                continue
            top = max(counts.values())
            want = min(i for i, k in counts.items() if k == top)
            assert lab.instance[c] == want and lab.purity[c] == pytest.approx(top / sum(counts.values()))
            assert lab.class_id[c] == (want % 3 + 1 if want else 0)
            assert lab.is_drone[c] == (lab.class_id[c] == 1)


@pytest.mark.parametrize("budget, want", [(None, 2), ("1", 1), ("4", 2), ("", 2), ("x", 2), ("0", 2)])
def test_inference_threads_stay_within_the_process_budget(monkeypatch, budget, want):
    """A bench worker runs with OMP_NUM_THREADS=1 (one worker per core); a classifier's own 2
    inference threads there made every worker's frames several times slower."""
    from skyscan.methods.voxnet import torch_threads

    if budget is None:
        monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    else:
        monkeypatch.setenv("OMP_NUM_THREADS", budget)
    before = torch.get_num_threads()
    with torch_threads(2):
        assert torch.get_num_threads() == want
    assert torch.get_num_threads() == before


def _inference_threads_in_this_process() -> int:
    from skyscan.methods.voxnet import torch_threads

    with torch_threads(2):
        return torch.get_num_threads()


def test_a_bench_worker_runs_a_classifier_s_inference_on_one_thread():
    from skyscan.bench.executors import LocalExecutor

    with LocalExecutor().pool(1) as pool:
        assert pool.submit(_inference_threads_in_this_process).result() == 1


class _FramesNotToTouch:
    """Training frames that fail if a fit reads them: the parameters must be refused first."""

    def __iter__(self):
        raise AssertionError("the fit segmented its training frames before checking its parameters")


@pytest.mark.parametrize("make, fragment", [
    (lambda: RbnnVoxNet(epochs=0), "epochs must be an integer >= 1, got 0"),
    (lambda: RbnnPointNet(lr=-1.0), "lr must be a finite number > 0, got -1.0"),
    (lambda: methods.create("rbnn-voxnet-kf", similarity_threshold=2.0),
     "similarity_threshold must be a number in (0, 1], got 2.0"),
], ids=["rbnn-voxnet", "rbnn-pointnet", "rbnn-voxnet-kf"])
def test_a_fit_refuses_bad_parameters_before_reading_its_training_frames(make, fragment):
    with pytest.raises(SkyscanError, match=re.escape(fragment)):
        make().fit(_FramesNotToTouch())
