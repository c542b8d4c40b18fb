"""Scene layout, trajectories and presets."""

from __future__ import annotations

import itertools
import time

import numpy as np
import pytest

from skyscan.config import from_dict
from skyscan.errors import ConfigError, LayoutError
from skyscan.generators.config import GroupConfig, SceneConfig
from skyscan.generators.catalogue import object_meshes
from skyscan.generators.layout import place
from skyscan.generators.presets import preset_names, resolve
from skyscan.generators.scenarios import build_objects
from skyscan.generators.scene import boxes_overlap
from skyscan.generators.trajectories import Segment, Trajectory


@pytest.mark.parametrize("seed", range(20))
def test_layout_respects_field_heights_and_margins(seed):
    cfg = SceneConfig(trees=(2, 4), primitives=(2, 4), drones=(2, 4))
    rng = np.random.default_rng(seed)
    objs = place(rng, cfg, object_meshes(rng, cfg))
    bounds = [o.world_bounds(0.0) for o in objs]
    for a, b in itertools.combinations(bounds, 2):
        assert not boxes_overlap(a, b, cfg.margin_m)
    for o, b in zip(objs, bounds):
        assert np.all(np.abs(b[:, :2]) <= cfg.field_size_m / 2 + 1e-9)
        pos = o.trajectory.position([0.0])[0]
        assert np.hypot(*pos[:2]) >= cfg.sensor_clearance_m
        if o.class_id == 1:
            assert cfg.drone_altitude_m[0] <= pos[2] <= cfg.drone_altitude_m[1]
        else:
            assert pos[2] == 0.0 and b[0, 2] == pytest.approx(0.0, abs=1e-9)
    assert [o.track_id for o in objs] == list(range(1, len(objs) + 1))


def test_impossible_layout_fails_quickly_with_a_clear_error():
    cfg = SceneConfig(field_size_m=12.0, trees=(30, 30), primitives=(0, 0), drones=(0, 0), max_tries=50)
    rng = np.random.default_rng(0)
    t0 = time.perf_counter()
    with pytest.raises(LayoutError, match=r"cannot place object \d+ of 30 \(tree.*12 m field after 50 tries"):
        place(rng, cfg, object_meshes(rng, cfg))
    assert time.perf_counter() - t0 < 30  # bounded, not a hang (generous: shared machines)


def test_background_avoids_the_swept_path_of_moving_drones():
    g = from_dict(GroupConfig, {"name": "x", "scenario": "linear", "frames": 20,
                                "scene": {"trees": [3, 3], "primitives": [3, 3], "drones": [2, 2]}})
    times = np.arange(21) * 0.1
    objs = build_objects(np.random.default_rng(5), g, 2.0, times)
    movers = [o for o in objs if o.moving]
    assert len(movers) == 2
    for m in movers:
        for o in objs:
            if not o.moving:
                for t in np.linspace(0.0, 2.0, 401):
                    assert not boxes_overlap(m.world_bounds(t), o.world_bounds(0.0), g.scene.margin_m)


def test_turning_trajectory_matches_the_circle_by_hand():
    # 10 m/s turning at pi/4 rad/s for 2 s: a quarter circle of radius 10 / (pi/4)
    tr = Trajectory((0, 0, 5), 0.0, 10.0, 0.0, (Segment(2.0, turn_rate_rps=np.pi / 4),))
    r = 10 / (np.pi / 4)
    np.testing.assert_allclose(tr.position([2.0])[0], (r, r, 5.0), atol=1e-9)
    np.testing.assert_allclose(tr.velocity([2.0])[0], (0.0, 10.0, 0.0), atol=1e-9)
    np.testing.assert_allclose(tr.position([3.0])[0], (r, r + 10, 5.0), atol=1e-9)  # straight after
    np.testing.assert_allclose(tr.position([-1.0])[0], (-10, 0, 5.0), atol=1e-9)  # before the start


def test_trajectory_velocity_is_the_derivative_of_position():
    tr = Trajectory((1, 2, 3), 0.3, 6.0, 0.5, (Segment(1.0, 2.0, 0.8, -0.5), Segment(1.5, -1.0, -0.4, 0.3)))
    t = np.linspace(0.01, 3.0, 50)
    h = 1e-6
    fd = (tr.position(t + h) - tr.position(t - h)) / (2 * h)
    np.testing.assert_allclose(fd, tr.velocity(t), atol=1e-5)
    assert not tr.is_static


def test_trajectory_position_is_the_integral_of_its_segments_motion():
    """Against numerical integration (SciPy's quad) of the motion each segment describes, written
    out here: speed s0 + a t at heading psi0 + w t, climb vz0 + az t, then constant velocity. An
    accelerating turn is where the closed form's constants matter (a derivative check cannot see
    them)."""
    from scipy.integrate import quad

    tr = Trajectory((1, 2, 3), 0.3, 6.0, 0.5, (Segment(1.0, 2.0, 0.8, -0.5), Segment(1.5, -1.0, -0.4, 0.3)))

    def v(t):
        if t < 1.0:
            psi, s, vz = 0.3 + 0.8 * t, 6.0 + 2.0 * t, 0.5 - 0.5 * t
        elif t < 2.5:
            u = t - 1.0
            psi, s, vz = 1.1 - 0.4 * u, 8.0 - u, 0.3 * u
        else:
            psi, s, vz = 0.5, 6.5, 0.45
        return np.array([s * np.cos(psi), s * np.sin(psi), vz])

    for t in (0.4, 1.0, 1.7, 2.5, 4.0):
        want = [1.0, 2.0, 3.0] + np.array([quad(lambda x: v(x)[k], 0.0, t, points=[1.0, 2.5], epsabs=1e-12)[0]
                                           for k in range(3)])
        np.testing.assert_allclose(tr.position([t])[0], want, atol=1e-8, err_msg=f"t = {t} s")


def test_every_preset_resolves():
    names = preset_names()
    assert {"tiny", "quick", "paper", "canopy-pass", "maneuver", "crossing", "range-sweep"} <= set(names)
    paper, preset = resolve("paper")
    assert preset == "paper" and sum(g.count for g in paper.groups) == 1000
    assert paper.train_fraction == 0.8 and paper.groups[0].sensor.model == "hdl64e"
    assert paper.groups[0].scene.field_size_m == 50.0 and paper.groups[0].scene.drone_altitude_m[1] == 12.5
    for name in names:
        cfg, _ = resolve(name)
        assert cfg.groups


def test_paper_preset_uses_the_papers_classes_only():
    # sections 2 and 4: trees, cubes, cylinders, prisms, pyramids, tori and drones; no sphere
    paper, _ = resolve("paper")
    assert set(paper.groups[0].scene.primitive_kinds) == {"cube", "cylinder", "prism", "pyramid", "torus"}
    g = paper.groups[0]
    kinds = {o.mesh.kind for seed in range(12)
             for o in build_objects(np.random.default_rng(seed), g, 0.1, np.array([0.0, 0.1]))}
    assert "sphere" not in kinds and {"cube", "torus", "quadcopter"} <= kinds


def test_user_yaml_overrides_a_preset(tmp_path):
    path = tmp_path / "mine.yaml"
    path.write_text("preset: paper\nseed: 5\nsensor:\n  noise: {range_sigma_m: 0.05}\n")
    cfg, preset = resolve(path)
    assert preset == "paper" and cfg.seed == 5
    assert cfg.groups[0].sensor.noise.range_sigma_m == 0.05
    assert cfg.groups[0].sensor.mount.height_m == 3.0  # the rest of the preset stands


@pytest.mark.parametrize("text, message", [
    ("preset: tiny\nscene: {treez: [1, 2]}\n", "unknown key 'scene.treez'"),
    ("preset: tiny\nsensor: {model: hdl32}\n", "sensor.model must be one of"),
    ("preset: nope\n", "unknown preset 'nope'"),
    ("name: x\n", "no groups of sequences"),
])
def test_bad_generator_config_names_key_and_file(tmp_path, text, message):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError) as e:
        resolve(path)
    assert message in str(e.value) and ("bad.yaml" in str(e.value) or "preset" in message)


def test_maneuvering_drones_stay_within_their_altitudes():
    g = from_dict(GroupConfig, {"name": "m", "scenario": "maneuver", "frames": 100, "background": False,
                                "scene": {"drones": [2, 2], "drone_altitude_m": [3.0, 8.0]}})
    times = np.linspace(0, 10, 201)
    for seed in range(10):
        for o in build_objects(np.random.default_rng(seed), g, 10.0, times):
            z = o.trajectory.position(times)[:, 2]
            assert 3.0 - 1e-9 <= z.min() and z.max() <= 8.0 + 1e-9
            # flying forwards, never backwards: the velocity along the heading stays above 0.5 * 4 m/s
            pos, yaw, vel = o.trajectory.state(times)
            forward = vel[:, 0] * np.cos(yaw) + vel[:, 1] * np.sin(yaw)
            assert forward.min() >= 0.5 * g.motion.speed_mps[0] - 1e-9


def test_printed_config_is_complete_and_resolves_to_itself(tmp_path, capsys):
    from skyscan.bench.cli import main
    from skyscan.config import config_sha256

    assert main(["generate", "quick", "--print-config"]) == 0
    path = tmp_path / "resolved.yaml"
    path.write_text(capsys.readouterr().out)
    again, preset = resolve(path)
    assert preset == "" and config_sha256(again) == config_sha256(resolve("quick")[0])


def test_a_lift_off_a_start_from_rest_or_a_turn_in_place_is_not_static():
    """An object at rest whose segments accelerate or turn moves: straight up at 1 m/s²
    (z = 2 + t²/2), along its heading at 2 m/s² (x = t²), or yawing in place at 0.5 rad/s (a
    hovering drone turning: yaw 1 rad after 2 s, in its label as in its cast); only rest with no
    acceleration and no turn is static."""
    from skyscan.generators.meshes import drone
    from skyscan.generators.scene import SceneObject

    up = Trajectory((0, 0, 2.0), 0.0, 0.0, 0.0, (Segment(4.0, climb_accel_mps2=1.0),))
    ahead = Trajectory((0, 0, 2.0), 0.0, 0.0, 0.0, (Segment(4.0, accel_mps2=2.0),))
    turning = Trajectory((0, 0, 2.0), 0.0, 0.0, 0.0, (Segment(4.0, turn_rate_rps=0.5),))
    still = Trajectory((0, 0, 2.0), 0.3, 0.0, 0.0, (Segment(4.0),))
    assert not up.is_static and not ahead.is_static and not turning.is_static and still.is_static
    np.testing.assert_allclose(up.position([2.0])[0], (0, 0, 4.0), atol=1e-12)
    np.testing.assert_allclose(ahead.position([2.0])[0], (4.0, 0, 2.0), atol=1e-12)
    obj = SceneObject(1, drone(np.random.default_rng(0), 0.5), turning)
    assert obj.moving
    centre, _, yaw, vel = obj.box(2.0)
    assert yaw == pytest.approx(1.0) and not vel.any()
    R, c = obj.pose([2.0])
    np.testing.assert_allclose(R[0][:2, :2], [[np.cos(1.0), -np.sin(1.0)], [np.sin(1.0), np.cos(1.0)]])
    assert SceneObject(2, obj.mesh, still).box(2.0)[2] == pytest.approx(0.3)


def test_a_trajectory_s_heading_turns_with_its_segments():
    """Heading 0.3 rad, turning at 0.5 rad/s for 2 s, then straight: 0.8 rad after 1 s, 1.3 after."""
    tr = Trajectory((0, 0, 0.0), 0.3, 5.0, 0.0, (Segment(2.0, turn_rate_rps=0.5),))
    np.testing.assert_allclose(tr.heading([0.0, 1.0, 2.0, 3.0]), [0.3, 0.8, 1.3, 1.3], atol=1e-12)
    np.testing.assert_allclose(tr.heading([1.0]), tr.state([1.0])[1])
    v = tr.velocity([3.0])[0]
    np.testing.assert_allclose(v, (5 * np.cos(1.3), 5 * np.sin(1.3), 0.0), atol=1e-12)


def test_boxes_overlap_by_hand():
    """The layout tests' oracle: two boxes overlap when they come closer than the margin on every
    axis at once."""
    a = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]])
    near = a + [1.2, 0.0, 0.0]  # 0.2 m apart along x, overlapping along y and z
    assert boxes_overlap(a, near, 0.3) and boxes_overlap(near, a, 0.3)
    assert not boxes_overlap(a, near, 0.1) and not boxes_overlap(near, a, 0.1)
    assert boxes_overlap(a, a + [0.5, 0.5, 0.5], 0.0)  # overlapping outright
    assert not boxes_overlap(a, a + [0.5, 0.5, 1.5], 0.3)  # 0.5 m apart along z alone


def test_world_vertices_are_the_scaled_turned_and_moved_mesh():
    """What the bare-cast reference of `skyscan perf generate` casts at: a cube of side 1 at scale
    2, yawed 90 degrees at (10, 0, 1), puts its local corner (0.5, 0.5, 0.5) at
    Rz(90°) (1, 1, 1) + (10, 0, 1) = (9, 1, 2); flying along its heading (+y) at 3 m/s, 2 s later at
    (9, 7, 2)."""
    import dataclasses

    import trimesh

    from scenes import mesh_object

    cube = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
    for speed, t, want in ((0.0, 0.0, (9.0, 1.0, 2.0)), (3.0, 2.0, (9.0, 7.0, 2.0))):
        obj = dataclasses.replace(mesh_object(cube, 1, "cube", Trajectory((10.0, 0.0, 1.0), np.pi / 2, speed)),
                                  scale=2.0)
        assert obj.moving == (speed > 0)
        corner = int(np.argmax(obj.mesh.vertices @ [1.0, 1.0, 1.0]))
        np.testing.assert_allclose(obj.mesh.vertices[corner], (0.5, 0.5, 0.5))
        got = obj.world_vertices(t)
        assert got.shape == obj.mesh.vertices.shape
        np.testing.assert_allclose(got[corner], want, atol=1e-12)
        np.testing.assert_allclose(obj.world_vertices()[corner], (9.0, 1.0, 2.0), atol=1e-12)  # t = 0
