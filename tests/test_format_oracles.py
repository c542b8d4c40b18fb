"""The format against oracles that do not share its code, each killing a hand mutation the rest of
the suite let through (see issue 6): poses with a tilted mount (not the identity every other
round-trip uses), and validate's topic-count and sequence-id checks."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from scipy.spatial.transform import Rotation

from skyscan.format import SequenceReader, validate_dataset, write_sequence
from skyscan.format.codec import decode_tf, encode_tf
from skyscan.frame import Frame
from skyscan.generators.sequence import generate_frames

from conftest import make_frames, make_info, resave_mcap
from scenes import group


def _tilted_pose() -> np.ndarray:
    pose = np.eye(4)
    pose[:3, :3] = Rotation.from_euler("ZYX", [30.0, -15.0, 5.0], degrees=True).as_matrix()
    pose[:3, 3] = (1.0, -2.0, 1.8)
    return pose


def test_a_tilted_pose_survives_the_file_and_other_decoders_agree(tmp_path: Path):
    """Mutants killed: decode_tf returning the inverse rotation; encode_tf dropping the rotation."""
    pose = _tilted_pose()
    msg = FrameTransform()
    msg.ParseFromString(encode_tf(pose, 5))  # protobuf itself, not our decoder
    q = np.array([msg.rotation.x, msg.rotation.y, msg.rotation.z, msg.rotation.w])
    want = Rotation.from_matrix(pose[:3, :3]).as_quat()
    assert np.allclose(q, want, atol=1e-12) or np.allclose(q, -want, atol=1e-12)
    assert (msg.translation.x, msg.translation.y, msg.translation.z) == (1.0, -2.0, 1.8)
    np.testing.assert_allclose(decode_tf(msg.SerializeToString()), pose, atol=1e-12)

    frames = [Frame(f.timestamp_ns, pose, f.points, f.objects) for f in make_frames(n_frames=2)]
    path = tmp_path / "tilted.mcap"
    write_sequence(path, make_info("tilted"), frames, "{}\n")
    for frame in SequenceReader(path):
        np.testing.assert_allclose(frame.sensor_pose, pose, atol=1e-12)


def test_a_tilted_mount_puts_the_ground_at_z_0_through_the_file(tmp_path: Path):
    """Points and pose read back from a file must agree with the world: with the mount pitched up
    15 degrees and yawed 30, the forward axis points to (cos 15 cos 30, cos 15 sin 30, sin 15)
    (by hand) and every ground point maps to z = 0."""
    g = group(mount={"height_m": 2.0, "pitch_deg": 15.0, "yaw_deg": 30.0})
    g = dataclasses.replace(g, scene=dataclasses.replace(g.scene, ground=True))
    (frame,) = generate_frames(g, np.random.SeedSequence(0), objects=[])
    path = tmp_path / "ground.mcap"
    write_sequence(path, make_info("ground"), [frame], "{}\n")
    (back,) = SequenceReader(path)
    R, t = back.sensor_pose[:3, :3], back.sensor_pose[:3, 3]
    c15, s15, c30, s30 = np.cos(np.radians(15)), np.sin(np.radians(15)), np.cos(np.radians(30)), np.sin(np.radians(30))
    np.testing.assert_allclose(R @ [1.0, 0.0, 0.0], [c15 * c30, c15 * s30, s15], atol=1e-12)
    np.testing.assert_allclose(t, [0.0, 0.0, 2.0])
    world = back.points.xyz.astype(np.float64) @ R.T + t
    assert len(world) > 50_000
    np.testing.assert_allclose(world[:, 2], 0.0, atol=2e-4)


def _resave_without_last(src: Path, dst: Path, topic: str) -> None:
    def last_on_topic(ch, m, msgs) -> bool:
        return ch.topic == topic and m.log_time == max(x.log_time for _, c, x in msgs if c.topic == topic)

    resave_mcap(src, dst, drop=last_on_topic, attachments=True)


def test_validate_reports_a_topic_with_fewer_messages(dataset: Path):
    """Mutant killed: validate's topic-count check removed. The boxes of the last frame are gone,
    frames and points still agree with the manifest."""
    path = dataset / "sequences" / "seq001.mcap"
    tmp = path.with_name(path.name + ".resaved")
    _resave_without_last(path, tmp, "/labels/boxes")
    tmp.replace(path)
    report = validate_dataset(dataset)
    assert report.problems == [f"{path}: topics have unequal message counts {{'/labels/boxes': 2}}"]


def test_validate_reports_a_file_of_another_sequence(dataset: Path):
    """Mutant killed: validate's sequence-id check removed. seq001.mcap is replaced by a file
    with the same frames that says it is seq999."""
    path = dataset / "sequences" / "seq001.mcap"
    write_sequence(path, make_info("seq999"), make_frames(seed=1), "handmade: true\n")
    report = validate_dataset(dataset)
    assert report.problems == [f"{path}: metadata says sequence 'seq999', the manifest 'seq001'"]
