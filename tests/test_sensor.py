"""The sensor model: rings, azimuth step, range limits, range noise, dropout."""

from __future__ import annotations

import numpy as np
import pytest

from skyscan.generators.config import NoiseConfig
from skyscan.generators.returns import detection_probability
from skyscan.generators.sequence import generate_frames

from scenes import group, surrounding_cylinder, wall

CALIBRATION = "/".join(__file__.split("/")[:-2]) + "/generators/data/hdl64e_s2_calibration.csv"


def _calibration() -> tuple[np.ndarray, np.ndarray]:
    """(elevation, azimuth offset) of each laser, degrees, read from the CSV by hand."""
    rows = sorted((ln.split(",") for ln in open(CALIBRATION) if ln[0].isdigit()), key=lambda r: int(r[0]))
    return np.array([float(r[1]) for r in rows]), np.array([float(r[2]) for r in rows])


def _calibrated_elevations() -> np.ndarray:
    return _calibration()[0]


def test_rings_recover_the_64_calibrated_elevations():
    g = group(mount={"height_m": 2.0})
    (frame,) = generate_frames(g, np.random.SeedSequence(0), objects=[surrounding_cylinder(30.0, 80.0, 2.0)])
    p = frame.points
    el = np.degrees(np.arctan2(p.xyz[:, 2], np.hypot(p.xyz[:, 0], p.xyz[:, 1])))
    want = _calibrated_elevations()
    assert len(want) == 64 and sorted(np.unique(p.ring)) == list(range(64))
    for ring in range(64):
        got = el[p.ring == ring]
        np.testing.assert_allclose(got, want[ring], atol=2e-4, err_msg=f"ring {ring}")
    # every ray of the sweep hit the wall: 2083 steps x 64 lasers
    assert len(p) == 2083 * 64


def test_azimuth_step_matches_rotation_rate():
    for hz, step in [(10.0, 0.1728), (5.0, 0.0864), (20.0, 0.3456)]:
        g = group(rotation_hz=hz, mount={"height_m": 2.0})
        (frame,) = generate_frames(g, np.random.SeedSequence(0),
                                   objects=[surrounding_cylinder(30.0, 80.0, 2.0)])
        p = frame.points
        ring0 = p.ring == 5
        az = np.degrees(np.arctan2(p.xyz[ring0, 1], p.xyz[ring0, 0]))
        d = -np.diff(np.unwrap(np.radians(az)))
        np.testing.assert_allclose(np.degrees(d), 360 * hz / 20833, atol=1e-4)
        assert 360 * hz / 20833 == pytest.approx(step, abs=1e-4)
        # firing times: one step per 1/20833 s
        t = p.t_offset_ns[ring0].astype(np.int64)
        np.testing.assert_allclose(np.diff(t), 1e9 / 20833, atol=1)


@pytest.mark.parametrize("radius", [0.92, 119.97])
def test_ranges_outside_limits_never_appear(radius):
    g = group(mount={"height_m": 2.0}, noise={"range_sigma_m": 0.05})
    (frame,) = generate_frames(g, np.random.SeedSequence(1),
                               objects=[surrounding_cylinder(radius, 400.0, 2.0)])
    r = np.linalg.norm(frame.points.xyz.astype(np.float64), axis=1)
    assert r.min() >= 0.9 - 1e-5 and r.max() <= 120.0 + 1e-4
    # the wall is within noise of a limit, so a good share of its returns were cut
    total = 2083 * 64
    assert 0.05 * total < len(r) < 0.95 * total


def test_range_noise_along_the_ray_has_the_configured_sigma():
    sigma = 0.02
    g = group(mount={"height_m": 2.0}, noise={"range_sigma_m": sigma})
    (frame,) = generate_frames(g, np.random.SeedSequence(2), objects=[wall(10.0, 2.0)])
    xyz = frame.points.xyz.astype(np.float64)
    r = np.linalg.norm(xyz, axis=1)
    d = xyz / r[:, None]
    residual = r - 10.0 / d[:, 0]  # true range to the plane x = 10 along each ray
    n = len(residual)
    assert n > 2000
    # sample std of n normal draws: sd(s) = sigma / sqrt(2 (n - 1)); allow 5 of them
    assert abs(residual.std(ddof=1) - sigma) < 5 * sigma / np.sqrt(2 * (n - 1))
    assert abs(residual.mean()) < 5 * sigma / np.sqrt(n)
    # noise is along the ray: the direction of every point is exactly its ray's, which follows by
    # hand from the calibration: step k = t_offset * 20833 Hz, azimuth -k * 0.1728 deg + offset
    el_deg, az_off_deg = _calibration()
    ring = frame.points.ring
    k = np.round(frame.points.t_offset_ns.astype(np.float64) * 20833 / 1e9)
    el = np.radians(el_deg[ring])
    az = np.radians(-k * 360 * 10 / 20833 + az_off_deg[ring])
    want = np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], axis=1)
    np.testing.assert_allclose(d, want, atol=2e-6)


def test_per_laser_bias_is_fixed_per_laser():
    g = group(mount={"height_m": 2.0}, noise={"per_laser_bias_sigma_m": 0.06})
    (frame,) = generate_frames(g, np.random.SeedSequence(3), objects=[wall(10.0, 2.0)])
    xyz = frame.points.xyz.astype(np.float64)
    r = np.linalg.norm(xyz, axis=1)
    residual = r - 10.0 / (xyz[:, 0] / r)
    per_ring = [residual[frame.points.ring == k] for k in np.unique(frame.points.ring)]
    assert all(np.ptp(x) < 1e-4 for x in per_ring)  # no per-ray noise: one offset per laser
    assert np.std([x.mean() for x in per_ring]) > 0.02


def test_detection_probability_is_half_at_the_reference():
    cfg = NoiseConfig()  # 10 % targets: p = 1/2 at 50 m head-on
    p = detection_probability(np.array([0.1, 0.8, 0.1, 0.1]), np.array([1.0, 1.0, 1.0, 0.5]),
                              np.array([50.0, 50 * np.sqrt(8), 25.0, 50 / np.sqrt(2)]), cfg)
    # 0.8 at 50 sqrt(8) m has the same q; at half the range q is 4x: 1 / (1 + 4**-4)
    np.testing.assert_allclose(p, [0.5, 0.5, 1 / (1 + 0.25**4), 0.5])


def test_returns_intensity_and_base_dropout_by_hand():
    """Without noise the intensity is reflectivity x cos(incidence) x exp(-2 attenuation range),
    clipped to 1; base_dropout drops that share of returns the detection model keeps (here a
    bright, near, head-on target: all of them)."""
    from skyscan.generators.returns import returns

    t = np.array([10.0, 20.0, 40.0, 5.0], np.float32)
    refl = np.array([0.5, 0.9, 0.3, 3.0], np.float32)
    cos = np.array([1.0, 0.5, 0.8, 1.0], np.float32)
    ring = np.zeros(4, np.uint16)
    cfg = NoiseConfig(range_sigma_m=0.0, dropout=False, attenuation_per_m=0.01, intensity_sigma=0.0)
    keep, r, inten = returns(t, refl, cos, ring, np.zeros(1), cfg, 1.0, 120.0, np.random.default_rng(0))
    assert keep.all()
    np.testing.assert_allclose(r, t)
    want = np.minimum(refl * cos * np.exp(-2 * 0.01 * t.astype(np.float64)), 1.0)
    np.testing.assert_allclose(inten, want, rtol=1e-6)
    n = 20_000
    hits = (np.full(n, 5.0, np.float32), np.full(n, 0.9, np.float32), np.ones(n, np.float32), np.zeros(n, np.uint16))
    half = NoiseConfig(range_sigma_m=0.0, base_dropout=0.5, intensity_sigma=0.0)
    keep, _, _ = returns(*hits, np.zeros(1), half, 1.0, 120.0, np.random.default_rng(1))
    assert keep.mean() == pytest.approx(0.5, abs=0.02)  # sd 0.0035


def test_ground_plane_is_scanned_when_asked():
    from skyscan.config import from_dict
    from skyscan.generators.config import GroupConfig

    g = from_dict(GroupConfig, {"name": "t", "background": False,
                                "sensor": {"mount": {"height_m": 2.0},
                                           "noise": {"range_sigma_m": 0.0, "dropout": False}},
                                "scene": {"ground": True}})
    (frame,) = generate_frames(g, np.random.SeedSequence(0), objects=[])
    p = frame.points
    assert set(np.unique(p.class_id)) == {9} and set(np.unique(p.instance)) == {0}
    np.testing.assert_allclose(p.xyz[:, 2], -2.0, atol=1e-4)  # the ground, seen from 2 m up
    r = np.linalg.norm(p.xyz, axis=1)
    assert r.max() <= 120.0 + 1e-4
    # every downward laser reaches the ground within 120 m: 2 m / sin(-el) <= 120 m
    el = np.radians(_calibrated_elevations())
    reach = (el < 0) & (2.0 / np.sin(-np.minimum(el, -1e-9)) <= 120.0)
    assert set(np.unique(p.ring)) == set(np.flatnonzero(reach))
