"""Confusers and airframes: the taxonomy rows, the meshes, and their place in a scene."""

from __future__ import annotations

import numpy as np
import pytest

from skyscan.config import from_dict
from skyscan.errors import ConfigError, LayoutError
from skyscan.generators import airframes, clutter
from skyscan.generators.config import GroupConfig, SceneConfig
from skyscan.generators.confusers import bounds_at
from skyscan.generators.catalogue import object_meshes, random_drone
from skyscan.generators.layout import place
from skyscan.generators.presets import resolve
from skyscan.generators.scenarios import build_objects
from skyscan.generators.scene import boxes_overlap
from skyscan.taxonomy import CLASSES, CONFUSER_NAMES, class_by_name, is_confuser, is_drone


def test_existing_class_ids_keep_their_meaning_and_confusers_are_not_drones():
    old = ["none", "drone", "tree", "cube", "cylinder", "prism", "pyramid", "torus", "sphere", "ground"]
    assert [c.name for c in CLASSES[:10]] == old and [c.id for c in CLASSES] == list(range(len(CLASSES)))
    assert set(CONFUSER_NAMES) == {"bird", "balloon", "pole_top", "sign", "lamp_head", "branch"}
    for name in CONFUSER_NAMES:
        cid = class_by_name(name).id
        assert cid >= 10 and is_confuser(cid) and not is_drone(cid)
    assert not is_confuser(class_by_name("drone").id) and not is_confuser(class_by_name("pole").id)
    colours = [c.color[:3] for c in CLASSES]
    assert len(set(colours)) == len(colours)


def _parts(mesh) -> int:
    return len(mesh.to_trimesh().split(only_watertight=False))


@pytest.mark.parametrize("kind, rotors", [("quadcopter", 4), ("hexacopter", 6), ("octocopter", 8)])
def test_multirotors_have_their_rotors_and_unit_span(kind, rotors):
    m = airframes.airframe(np.random.default_rng(0), kind)
    assert m.kind == kind and m.class_id == class_by_name("drone").id
    # two body boxes, and an arm, a motor and a propeller per rotor
    assert _parts(m) == 2 + 3 * rotors
    reach = np.hypot(m.vertices[:, 0], m.vertices[:, 1]).max()
    assert 0.4 < reach <= 0.5 + 0.015  # a blade tip at half the span, plus its half width


def test_payload_and_landing_gear_hang_below_the_body():
    bare = airframes.airframe(np.random.default_rng(0), "quadcopter")
    geared = airframes.airframe(np.random.default_rng(0), "quadcopter", gear=True)
    loaded = airframes.airframe(np.random.default_rng(0), "quadcopter", payload=True, gear=True)
    assert geared.bounds[0, 2] < bare.bounds[0, 2] - 0.1
    assert _parts(geared) == _parts(bare) + 2 * (2 + 1)  # per side: two struts and a skid
    assert _parts(loaded) == _parts(geared) + 1


def test_fixed_wing_and_vtol_span_wingtip_to_wingtip():
    fw = airframes.airframe(np.random.default_rng(1), "fixed_wing")
    vtol = airframes.airframe(np.random.default_rng(1), "vtol")
    for m in (fw, vtol):
        assert m.bounds[1, 1] - m.bounds[0, 1] == pytest.approx(1.0)
    # fuselage, wing, tailplane, fin, propeller; a quadplane adds two booms and four rotors
    assert _parts(fw) == 5
    assert _parts(vtol) == 5 + 2 + 4 * 2
    with pytest.raises(ValueError, match="known: quadcopter"):
        airframes.airframe(np.random.default_rng(0), "blimp")


def test_clutter_meshes_are_their_class_and_size():
    rng = np.random.default_rng(3)
    b = clutter.balloon(rng, 0.8)
    assert b.class_id == class_by_name("balloon").id
    assert b.bounds[1, 0] - b.bounds[0, 0] == pytest.approx(0.8, rel=0.02)
    s = clutter.sign(rng, 1.0)
    assert s.class_id == class_by_name("sign").id and s.bounds[1, 1] - s.bounds[0, 1] <= 1.0 + 1e-9
    for kind, fn in clutter.MOUNTED.items():
        assert fn(rng, 0.6).class_id == class_by_name(kind).id
    p = clutter.pole(rng, 5.0)
    assert p.bounds[0, 2] == pytest.approx(0.0) and p.bounds[1, 2] == pytest.approx(5.0)
    br = clutter.branch(rng, 1.5)
    assert br.class_id == class_by_name("branch").id and np.ptp(br.vertices, axis=0).max() < 2.5


def _group(confusers: dict, frames: int = 1, **scene) -> GroupConfig:
    return from_dict(GroupConfig, {"name": "t", "frames": frames, "scene": {"confusers": confusers, **scene}})


def test_confusers_are_placed_at_their_heights_apart_from_everything():
    c = {"birds": [3, 3], "bird_altitude_m": [2.0, 6.0], "balloons": [1, 1], "balloon_altitude_m": [3.0, 4.0],
         "mounted": [2, 2], "mounted_height_m": [2.5, 5.0], "branches": [1, 1]}
    g = _group(c, trees=[1, 1], primitives=[1, 1], drones=[1, 1])
    objs = build_objects(np.random.default_rng(0), g, 0.1, np.array([0.0, 0.1]))
    names = [class_by_name(n).id for n in ("bird", "balloon", "pole_top", "sign", "lamp_head", "pole", "branch")]
    labelled = [o for o in objs if o.labelled]
    ids = [o.track_id for o in labelled]
    assert len(set(ids)) == len(ids)  # one label per track: a bird's wings share its body's id
    count = lambda name: sum(o.class_id == class_by_name(name).id for o in labelled)  # noqa: E731
    assert count("bird") == 3 and count("balloon") == 1 and count("branch") == 1 and count("pole") == 2
    assert sum(o.class_id == class_by_name("bird").id for o in objs) == 9  # body and two wings each
    for o in labelled:
        if o.class_id == class_by_name("bird").id:
            assert 2.0 <= o.trajectory.start[2] <= 6.0 and o.moving
        if o.class_id in names[2:5]:  # a fixture sits on its pole (the next track id)
            (pole,) = [p for p in labelled if p.track_id == o.track_id + 1]
            assert pole.class_id == class_by_name("pole").id
            assert pole.world_bounds()[1, 2] == pytest.approx(o.trajectory.start[2] - 0.01)
            assert 2.5 <= o.trajectory.start[2] <= 5.0
    # nothing comes within the margin of anything else (a pole carries its fixture, a branch
    # touches its own tree)
    solid = [o for o in labelled if o.class_id not in (class_by_name("branch").id, class_by_name("pole").id)]
    for i, a in enumerate(solid):
        for b in solid[i + 1:]:
            assert not boxes_overlap(bounds_at(a, np.zeros(1))[0], bounds_at(b, np.zeros(1))[0], 0.49)


def test_confusers_keep_the_margin_in_a_crowded_field():
    c = {"birds": [6, 6], "bird_altitude_m": [1.0, 4.0], "balloons": [3, 3], "balloon_altitude_m": [1.0, 4.0],
         "mounted": [3, 3], "mounted_height_m": [2.0, 4.0]}
    g = _group(c, field_size_m=18.0, trees=[0, 0], primitives=[2, 2], drones=[2, 2], drone_altitude_m=[1.0, 4.0])
    times = np.array([0.0, 0.1])
    for seed in range(3):
        objs = [o for o in build_objects(np.random.default_rng(seed), g, 0.1, times)
                if o.labelled and o.class_id != class_by_name("pole").id]
        bounds = [np.broadcast_to(bounds_at(o, times), (2, 2, 3)) for o in objs]  # per instant
        for i, a in enumerate(bounds):
            for b in bounds[i + 1:]:
                assert not any(boxes_overlap(a[k], b[k], 0.49) for k in range(2))


def test_no_confusers_draws_nothing_extra():
    # a scene without confusers is drawn exactly as before they existed: the background alone
    # takes the random stream, so the noise drawn after it is the same too
    g = _group({"birds": [0, 0]})
    rng_a, rng_b = np.random.default_rng(5), np.random.default_rng(5)
    a = build_objects(rng_a, g, 0.1, np.array([0.0, 0.1]))
    b = place(rng_b, g.scene, object_meshes(rng_b, g.scene), sweep_times=np.array([0.0, 0.1]))
    assert [(o.track_id, o.mesh.kind, o.trajectory.start) for o in a] == [
        (o.track_id, o.mesh.kind, o.trajectory.start) for o in b]
    assert rng_a.bit_generator.state == rng_b.bit_generator.state


def test_too_many_confusers_for_the_field_say_so():
    g = _group({"birds": [60, 60]}, field_size_m=12.0, trees=[0, 0], primitives=[0, 0], drones=[0, 0], max_tries=20)
    with pytest.raises(LayoutError, match="cannot place a bird confuser"):
        build_objects(np.random.default_rng(0), g, 0.1, np.array([0.0, 0.1]))


def test_confuser_config_errors_name_the_key():
    with pytest.raises(ConfigError, match="birds must be a range"):
        from_dict(SceneConfig, {"confusers": {"birds": [3, 1]}}, source="x.yaml", prefix="scene")
    with pytest.raises(ConfigError, match="scene.confusers.mounted_kinds"):
        from_dict(SceneConfig, {"confusers": {"mounted_kinds": ["tower"]}}, source="x.yaml", prefix="scene")
    with pytest.raises(ConfigError, match="scene.airframes"):
        from_dict(SceneConfig, {"airframes": ["blimp"]}, source="x.yaml", prefix="scene")


def test_birds_keep_near_the_sensor_over_a_long_sequence():
    # 10-15 m/s for 10 s would carry a bird 100-150 m away; turning back at >= 60 deg/s, its turning
    # circle is at most 2 x 15 / 1.05 = 29 m across, so it strays at most that far past the line
    g = _group({"birds": [6, 6], "gliding_fraction": 0.0, "keep_within_m": 20.0, "bird_speed_mps": [10, 15]},
               frames=100, field_size_m=60.0, trees=[0, 0], primitives=[0, 0], drones=[0, 0])
    objs = build_objects(np.random.default_rng(1), g, 10.0, np.linspace(0, 10, 11))
    t = np.linspace(0, 10, 201)
    for o in objs:
        if o.labelled:
            r = np.hypot(*o.trajectory.position(t)[:, :2].T)
            assert r.max() < max(r[0], 20.0) + 30.0


def test_airframe_pool_mixes_kinds_scaled_to_their_span():
    cfg = from_dict(SceneConfig, {"airframes": ["octocopter", "fixed_wing"], "drone_span_m": [0.2, 2.0]})
    bodies = [random_drone(np.random.default_rng(k), cfg) for k in range(40)]
    assert {b.mesh.kind for b in bodies} == {"octocopter", "fixed_wing"}
    assert all(0.2 <= b.scale <= 2.0 for b in bodies)


def test_hard_preset_has_the_paper_layout_with_confusers():
    hard, name = resolve("hard")
    paper, _ = resolve("paper")
    assert name == "hard" and hard.seed != paper.seed
    h, p = hard.groups[0], paper.groups[0]
    assert h.scene.confusers.any and h.scene.airframes
    # the same layout as paper: single-frame scenes, split 4:1, the same sensor and field
    assert (h.scenario, h.count, h.frames, hard.train_fraction) == (p.scenario, p.count, p.frames,
                                                                     paper.train_fraction)
    assert h.sensor == p.sensor and h.scene.field_size_m == p.scene.field_size_m


def test_hard_tracking_puts_drones_and_flapping_birds_in_one_sky():
    cfg, _ = resolve("hard-tracking")
    g = cfg.groups[0]
    assert g.frames > 1 and g.scenario != "static" and g.scene.confusers.birds[0] >= 1
    objs = build_objects(np.random.default_rng(2), g, 5.0, np.linspace(0, 5.0, 51))
    drones = [o for o in objs if o.class_id == class_by_name("drone").id]
    flock = [o for o in objs if o.labelled and o.class_id == class_by_name("bird").id]
    assert drones and len(flock) >= 3 and all(o.moving for o in drones + flock)
    # across frames a rigid drone keeps its box, a flapping bird's box changes with its wings
    t = np.arange(5) * 0.1
    assert np.ptp([drones[0].box(k)[1] for k in t], axis=0).max() < 1e-9
    flapping = [b for b in flock if b.parts[0].joint.amplitude_rad > 0 and b.parts[0].joint.flaps == 0]
    assert flapping and all(np.ptp([b.box(k)[1][2] for k in t]) > 0.02 * b.scale for b in flapping)


def test_gliding_birds_circle_banked_into_the_turn():
    g = _group({"birds": [8, 8], "gliding_fraction": 1.0, "bank_deg": [10.0, 25.0]}, frames=20,
               trees=[0, 0], primitives=[0, 0], drones=[0, 0], field_size_m=80.0)
    objs = build_objects(np.random.default_rng(4), g, 2.0, np.linspace(0, 2.0, 21))
    bodies = [o for o in objs if o.labelled]
    assert len(bodies) == 8
    for b in bodies:
        (seg,) = b.trajectory.segments
        radius = b.trajectory.speed_mps / abs(seg.turn_rate_rps)
        assert 8.0 <= radius <= 25.0
        left, right = b.parts
        assert left.joint.amplitude_rad == 0.0  # still wings
        tilt = left.joint.elevation(np.zeros(1))[0] - right.joint.elevation(np.zeros(1))[0]
        # a left turn (counter-clockwise) lowers the left wing: 2 x bank of 10-25 degrees
        assert np.sign(tilt) == -np.sign(seg.turn_rate_rps)
        assert np.deg2rad(20) - 1e-9 <= abs(tilt) <= np.deg2rad(50) + 1e-9


def test_the_test_split_draws_its_own_birds():
    from skyscan.generators.config import TEST_POOL_SEED_OFFSET
    from skyscan.generators.dataset import test_pools
    g = _group({"birds": [1, 1], "pool_seed": 3})
    assert test_pools(g).scene.confusers.pool_seed == 3 + TEST_POOL_SEED_OFFSET
    assert test_pools(g).scene.confusers.birds == (1, 1)
