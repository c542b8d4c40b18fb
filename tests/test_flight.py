"""Bounded flights: OU motion, the barrier, and clearance between every pair of objects."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

from skyscan.config import from_dict
from skyscan.generators.config import GroupConfig
from skyscan.generators.motion import FlightBox, fly, maneuver_command, ou_command
from skyscan.generators.scenarios import build_objects
from skyscan.generators.sensors import sensor_model, sweep_rays
from skyscan.generators.trajectories import PiecewiseAccel

FIELD = 25.0  # half of a 50 m field
BOX = FlightBox(np.array([-FIELD + 0.6, -FIELD + 0.6, 3.0]), np.array([FIELD - 0.6, FIELD - 0.6, 5.0]),
                np.array([6.0, 6.0, 3.0]))
ACCEL = np.array([8.0, 8.0, 4.0])


def _inside(traj, box: FlightBox, duration_s: float, step_s: float = 0.005) -> bool:
    p = traj.position(np.arange(0.0, duration_s, step_s))
    return bool(np.all(p >= box.lo - 1e-9) and np.all(p <= box.hi + 1e-9))


def _ou_flight(seed: int, duration_s: float = 60.0, box: FlightBox = BOX, speed: float = 8.0,
               theta: float = 0.5, sigma: float = 0.3):
    rng = np.random.default_rng(seed)
    heading = rng.uniform(0, 2 * np.pi)
    start = np.array([rng.uniform(-10, 10), rng.uniform(-10, 10), 4.0])
    v = speed * np.array([np.cos(heading), np.sin(heading), 0.0])
    cmd = ou_command(rng, v, theta, np.array([sigma, sigma, 0.1]), 0.2, box, 4.0, 0.3, 3.0)
    return fly(start, v, duration_s, box, cmd, ACCEL)


@pytest.mark.parametrize("seed", range(40))
def test_linear_flights_of_a_minute_stay_in_the_field_and_their_band(seed):
    # the old random-walk jitter left the band in seconds; every instant is checked here (5 ms)
    traj = _ou_flight(seed, speed=np.random.default_rng(seed).uniform(4, 12))
    assert _inside(traj, BOX, 60.0)


def test_barrier_holds_against_a_command_that_flies_into_the_corner():
    # the command always wants 30 m/s up and out: only the barrier keeps the drone in its box
    box = FlightBox(np.array([-5.0, -5.0, 1.0]), np.array([5.0, 5.0, 2.0]), np.array([4.0, 4.0, 2.0]))
    traj = fly(np.zeros(3) + [0, 0, 1.5], np.array([3.0, -2.0, 0.5]), 30.0, box,
               lambda t, p, v: np.array([30.0, -30.0, 30.0]), np.array([20.0, 20.0, 20.0]))
    assert _inside(traj, box, 30.0, 0.001)
    # and it does reach the corner it was pushed to (the barrier brakes, it does not freeze)
    end = traj.position([30.0])[0]
    np.testing.assert_allclose(end, (5.0, -5.0, 2.0), atol=0.5)


def test_a_start_that_cannot_stop_in_its_box_is_refused():
    with pytest.raises(ValueError, match="too fast to stop"):
        fly(np.array([4.0, 0.0, 1.5]), np.array([10.0, 0, 0]), 1.0,
            FlightBox(np.array([-5.0, -5, 1]), np.array([5.0, 5, 2]), np.array([4.0, 4, 2])),
            lambda t, p, v: v, ACCEL)


def test_ou_velocity_has_the_stationary_spread_and_correlation_of_theory():
    # far from every edge: v - mean is OU with sd sigma and autocorrelation exp(-theta lag)
    huge = FlightBox(np.array([-1e5, -1e5, -1e5]), np.array([1e5, 1e5, 1e5]), np.array([6.0, 6.0, 3.0]))
    theta, sigma = 0.5, 0.4
    dev = []
    for seed in range(3):
        traj = _ou_flight(seed, 600.0, huge, 8.0, theta, sigma)
        t = np.arange(20.0, 600.0, 0.2)
        v = traj.velocity(t)
        mean = traj.velocities[0]
        dev.append(v[:, 0] - mean[0])
    dev = np.concatenate(dev)
    assert np.std(dev) == pytest.approx(sigma, rel=0.15)
    lag = 5  # 1 s
    r = np.corrcoef(dev[:-lag], dev[lag:])[0, 1]
    assert r == pytest.approx(np.exp(-theta * 1.0), abs=0.1)


def test_maneuvering_flights_of_a_minute_stay_in_the_field_and_band():
    for seed in range(10):
        rng = np.random.default_rng(seed)
        h = rng.uniform(0, 2 * np.pi)
        v = 10.0 * np.array([np.cos(h), np.sin(h), 0.0])
        cmd = maneuver_command(rng, 10.0, h, (2.0, 15.0), np.deg2rad((20.0, 60.0)), (0.5, 1.5), BOX, 0.2)
        traj = fly(np.array([0.0, 5.0, 4.0]), v, 60.0, BOX, cmd, ACCEL)
        assert _inside(traj, BOX, 60.0)
        # it does maneuver: it climbs and turns
        z = traj.position(np.arange(0, 60, 0.1))[:, 2]
        assert z.max() - z.min() > 1.0
        assert np.ptp(np.unwrap(traj.heading(np.arange(0, 60, 0.1)))) > np.pi


def test_piecewise_acceleration_by_hand():
    # 1 s at a = (2, 0, -1) from v = (1, 1, 0), then constant velocity
    tr = PiecewiseAccel(np.array([0.0, 1.0]), np.array([[0.0, 0, 5], [2.0, 1, 4.5]]),
                        np.array([[1.0, 1, 0], [3.0, 1, -1]]), np.array([[2.0, 0, -1], [0.0, 0, 0]]))
    np.testing.assert_allclose(tr.position([0.5])[0], (0.5 + 0.25, 0.5, 5 - 0.125))
    np.testing.assert_allclose(tr.position([3.0])[0], (2 + 6, 3, 4.5 - 2))
    np.testing.assert_allclose(tr.heading([0.0, 3.0]), [np.pi / 4, np.arctan2(1, 3)])
    t = np.linspace(0.01, 2.5, 40)
    fd = (tr.position(t + 1e-6) - tr.position(t - 1e-6)) / 2e-6
    np.testing.assert_allclose(fd, tr.velocity(t), atol=1e-5)
    # heading north, accelerating (2, -1): after 1 s the velocity is (2, 0), heading east; the yaw
    # follows the velocity inside a step, not the step's first heading
    turn = PiecewiseAccel(np.array([0.0]), np.array([[0.0, 0, 5]]), np.array([[0.0, 1, 0]]),
                          np.array([[2.0, -1, 0]]))
    np.testing.assert_allclose(turn.heading([0.0, 1.0]), [np.pi / 2, 0.0], atol=1e-12)


def test_a_hovering_climb_keeps_the_last_heading():
    """Flying north-east, then climbing straight up (no horizontal speed), then east: the yaw is the
    last horizontal heading while it hovers, however fast it climbs."""
    tr = PiecewiseAccel(np.array([0.0, 1.0, 2.0]), np.array([[0.0, 0, 5], [1.0, 1, 5], [1.0, 1, 8]]),
                        np.array([[1.0, 1, 0], [0.0, 0, 3], [2.0, 0, 0]]), np.zeros((3, 3)))
    np.testing.assert_allclose(tr.heading([0.5, 1.5, 2.5]), [np.pi / 4, np.pi / 4, 0.0], atol=1e-12)


def _vertex_boxes(obj, t: np.ndarray) -> np.ndarray:
    """(T, 2, 3) axis-aligned bounds of the object's world-frame vertices at each instant
    (one row for an object that does not move)."""
    pos, yaw, _ = obj.trajectory.state(t if obj.moving else t[:1])
    R = Rotation.from_euler("z", yaw[:, None]).as_matrix()
    local = obj.scale * obj.mesh.vertices
    local = local[ConvexHull(local).vertices]  # the extremes of a rotated point set are hull vertices
    v = np.einsum("tij,kj->tki", R, local) + pos[:, None, :]
    return np.stack([v.min(axis=1), v.max(axis=1)], axis=1)


def _box_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Euclidean distance between boxes a and b, row by row (0 where they overlap)."""
    gap = np.maximum(0.0, np.maximum(b[:, 0] - a[:, 1], a[:, 0] - b[:, 1]))
    return np.linalg.norm(gap, axis=1)


def _firing_times(frames: int, every: int = 1) -> np.ndarray:
    """Every ``every``-th firing time of an HDL-64E at 10 Hz over ``frames`` sweeps, s."""
    rays = sweep_rays(sensor_model("hdl64e"), 10.0)
    steps = rays.t_offset_ns[:: rays.lasers][::every] * 1e-9
    return (np.arange(frames)[:, None] * 0.1 + steps[None, :]).ravel()


@pytest.mark.parametrize(("scenario", "speed", "seed"), [
    ("linear", [10.0, 15.0], 3), ("linear", [10.0, 15.0], 5), ("maneuver", [6.0, 12.0], 2),
    ("maneuver", [6.0, 12.0], 3), ("crossing", [3.0, 6.0], 4), ("crossing", [3.0, 6.0], 5)])
def test_every_pair_of_objects_keeps_the_margin_at_every_firing_time(scenario, speed, seed):
    # three fast drones and a crowded background in a small field: the case that used to collide
    g = from_dict(GroupConfig, {
        "name": "x", "scenario": scenario, "frames": 20,
        "scene": {"field_size_m": 24.0, "drones": [4, 4], "trees": [1, 1], "primitives": [2, 2],
                  "drone_altitude_m": [2.0, 3.0], "margin_m": 0.5},
        "motion": {"speed_mps": speed, "range_m": [4.0, 8.0], "drones": [3, 3]}})
    objs = build_objects(np.random.default_rng(seed), g, 2.0, np.arange(21) * 0.1)
    assert sum(o.moving for o in objs) == (3 if scenario == "crossing" else 4)
    t = _firing_times(20, every=2)
    boxes = [_vertex_boxes(o, t) for o in objs]
    for a, b in itertools.combinations(boxes, 2):
        assert _box_distance(a, b).min() >= 0.5 - 1e-6
    for o, b in zip(objs, boxes):
        assert np.all(b[:, 0, 2] >= 0.0)  # nothing below the ground
        assert np.all(np.abs(b[:, :, :2]) <= 12.0 + 1e-9)  # inside the field


@pytest.mark.parametrize("scenario", ["linear", "maneuver"])
def test_generated_drones_of_a_minute_keep_their_1_m_band_and_the_field(scenario):
    # the scenario's wiring: the band and field from the config, the drone's reach and height
    g = from_dict(GroupConfig, {"name": "x", "scenario": scenario, "frames": 600, "background": False,
                                "scene": {"drones": [3, 3]},
                                "motion": {"speed_mps": [6.0, 12.0], "altitude_m": [5.5, 6.5]}})
    t = np.arange(0.0, 60.0, 0.01)
    for seed in range(4):
        for o in build_objects(np.random.default_rng(seed), g, 60.0, np.array([0.0, 60.0])):
            b = _vertex_boxes(o, t)
            z = o.trajectory.position(t)[:, 2]
            assert z.min() >= 5.5 - 1e-9 and z.max() <= 6.5 + 1e-9
            assert np.all(np.abs(b[:, :, :2]) <= 25.0 + 1e-9) and np.all(b[:, 0, 2] > 0.0)


def test_a_maneuver_heading_out_of_the_field_turns_towards_its_centre():
    """Near the field's edge at 10 m/s, where 2 s ahead is outside and the heading is more than 60
    degrees off the centre's direction: whatever leg the programme drew, it turns towards the
    centre at the fastest rate, 60 deg/s * 0.2 s, and holds its height. The side is the shorter
    way round (the sign of heading x inward):
    - from (24, 3) heading +x, the centre is behind and to the right: a right turn;
    - from (24, 0) heading +x, it is dead behind (cross 0): a left turn, by convention;
    - from (24, 3) heading 0.4 rad, it lies 164 degrees to the left: a left turn;
    - from (24, 10) heading +y, it is 113 degrees to the left (heading only 90 degrees off it,
      but still not within 60): a left turn."""
    turn = np.deg2rad(60.0) * 0.2
    for p, heading, side in (((24.0, 3.0, 4.0), 0.0, -1.0), ((24.0, 0.0, 4.0), 0.0, 1.0),
                             ((24.0, 3.0, 4.0), 0.4, 1.0), ((24.0, 10.0, 4.0), np.pi / 2, 1.0)):
        v = 10.0 * np.array([np.cos(heading), np.sin(heading), 0.0])
        want = heading + side * turn
        for seed in range(5):
            cmd = maneuver_command(np.random.default_rng(seed), 10.0, heading, (2.0, 15.0),
                                   np.deg2rad((20.0, 60.0)), (0.5, 1.5), BOX, 0.2)
            got = cmd(0.0, np.array(p), v)
            np.testing.assert_allclose(got, (10 * np.cos(want), 10 * np.sin(want), 0.0), atol=1e-12)


def test_a_maneuver_climbs_towards_the_middle_of_the_band_from_its_edges():
    """The band is 3-5 m (middle 4 m): from 4.6 m (past a quarter of the band from the middle) a
    climbing leg descends, from 3.4 m it climbs, at 0.5-1.5 m/s."""
    box = FlightBox(BOX.lo, BOX.hi, BOX.brake_mps2)
    for z, sign in ((4.6, -1.0), (3.4, 1.0)):
        climbs = []
        for seed in range(40):
            cmd = maneuver_command(np.random.default_rng(seed), 5.0, 0.0, (2.0, 15.0),
                                   np.deg2rad((20.0, 60.0)), (0.5, 1.5), box, 0.2)
            vz = cmd(0.0, np.array([0.0, 0.0, z]), np.array([5.0, 0.0, 0.0]))[2]
            if vz != 0:
                climbs.append(vz)
        assert len(climbs) >= 5  # a quarter of the legs climb
        assert all(0.5 <= sign * v <= 1.5 for v in climbs), climbs


def test_a_maneuver_already_heading_inwards_is_left_to_its_leg():
    """From (24, 20) at 15 m/s heading 170 degrees, 2 s ahead is outside (y = 25.2 m past 24.4),
    but the heading is within 60 degrees of the centre's direction (220 degrees): no avoiding turn
    (which would be 40 deg/s * 0.2 s = 8 degrees to the left); the leg drawn decides."""
    heading = np.deg2rad(170.0)
    v = 15.0 * np.array([np.cos(heading), np.sin(heading), 0.0])
    avoid = heading + np.deg2rad(40.0) * 0.2
    avoided = (15 * np.cos(avoid), 15 * np.sin(avoid), 0.0)
    for seed in range(20):
        cmd = maneuver_command(np.random.default_rng(seed), 15.0, heading, (2.0, 15.0),
                               np.deg2rad((20.0, 40.0)), (0.5, 1.5), BOX, 0.2)
        got = cmd(0.0, np.array([24.0, 20.0, 4.0]), v)
        assert not np.allclose(got, avoided, atol=1e-9)
