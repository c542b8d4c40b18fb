"""Velodyne PCAP: a generated VLP-16 sweep as the sensor's packets, decoded by velodyne-decoder.

The decoder applies what the VLP-16 User Manual documents and skyscan's ``vlp16`` model leaves out,
so the expected points are derived here from the manual: channel ``c`` fires ``c * 2.304`` us
after its firing sequence starts (the head turns on meanwhile: 0.2 degrees per 55.296 us at 10 Hz),
each laser sits a few mm above or below the optical centre (the manual's vertical corrections),
distances come in 2 mm steps, azimuths in 0.01 degree steps.
"""

from __future__ import annotations

import dataclasses
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
import yaml

import skyscan
from skyscan.bench.interop import velodyne
from skyscan.errors import ConfigError, FormatError
from skyscan.generators.presets import resolve
from skyscan.generators.sequence import generate_frames
from skyscan.generators.sensors import sensor_model

#: VLP-16 User Manual, vertical correction of channels 0..15 (mm)
VERTICAL_MM = [11.2, -0.7, 9.7, -2.2, 8.1, -3.7, 6.6, -5.1, 5.1, -6.6, 3.7, -8.1, 2.2, -9.7, 0.7, -11.2]
#: elevation of channels 0..15 (degrees)
ELEVATION = [-15, 1, -13, 3, -11, 5, -9, 7, -7, 9, -5, 11, -3, 13, -1, 15]


@pytest.fixture(scope="module")
def capture(tmp_path_factory):
    cfg, _ = resolve("tiny")
    g = cfg.groups[0]
    g = dataclasses.replace(g, frames=3, sensor=dataclasses.replace(g.sensor, model="vlp16"),
                            scene=dataclasses.replace(g.scene, ground=True))
    frames = list(generate_frames(g, np.random.SeedSequence(11)))
    path = tmp_path_factory.mktemp("pcap") / "sweeps.pcap"
    model = sensor_model("vlp16")
    n = velodyne.write_pcap(path, velodyne.vlp16_packets(frames, model.firing_rate_hz, g.sensor.rotation_hz))
    assert n == 3 * 75  # 1800 firing sequences a sweep at 10 Hz, 24 a packet
    return frames, path


def _capture_points(frames) -> tuple:
    """Every point of a run of frames, ordered by ring then absolute firing time."""
    ring = np.concatenate([f.points.ring for f in frames])
    t = np.concatenate([f.timestamp_ns + f.points.t_offset_ns.astype(np.int64) for f in frames])
    k = np.lexsort((t, ring))
    xyz = np.concatenate([f.points.xyz for f in frames]).astype(np.float64)
    inten = np.concatenate([f.points.intensity for f in frames])
    return ring[k], t[k], xyz[k], inten[k]


def test_decoded_capture_matches_our_geometry_and_the_manual(capture, tmp_path: Path):
    frames, path = capture
    velodyne.import_pcap(path, "vlp16", tmp_path / "ds")
    ds = skyscan.open(tmp_path / "ds")
    assert not ds.labelled and ds[0].info.sensor == "vlp16"
    (seq,) = ds.sequences
    decoded = list(seq)
    # the decoder cuts sweeps at packet boundaries, so they may start a packet later than ours
    assert len(decoded) == len(frames) and decoded[0].timestamp_ns == frames[0].timestamp_ns
    ring_a, t_a, xyz, inten_a = _capture_points(frames)
    ring_b, t_b, xyz_b, inten_b = _capture_points(decoded)
    assert len(ring_b) == len(ring_a) > 10_000
    np.testing.assert_array_equal(ring_b, ring_a)  # rings numbered from the lowest beam
    ch = velodyne.VLP16_CHANNEL_OF_RING[ring_a]
    r = np.rint(np.linalg.norm(xyz, axis=1) / 0.002) * 0.002
    el = np.deg2rad(np.asarray(ELEVATION, float)[ch])
    np.testing.assert_allclose(el, np.arcsin(xyz[:, 2] / np.linalg.norm(xyz, axis=1)), atol=1e-6)
    lag_deg = ch * 2.304 / 55.296 * 0.2  # the head turns on (clockwise) while the channels fire
    az = np.arctan2(xyz[:, 1], xyz[:, 0]) - np.deg2rad(lag_deg)
    want = np.stack([r * np.cos(el) * np.cos(az), r * np.cos(el) * np.sin(az),
                     r * np.sin(el) + np.asarray(VERTICAL_MM)[ch] / 1000], axis=1)
    err = np.linalg.norm(xyz_b - want, axis=1)
    tol = 1e-3 + 0.005 * np.pi / 180 * r + 1e-4  # 2 mm distance steps, 0.01 degree azimuth steps
    assert (err <= tol).all(), np.max(err - tol)
    # firing times: our firing sequence's start plus the channel's 2.304 us, within the 0.26 us a
    # sequence by which skyscan's 18 kHz differs from the manual's 55.296 us (24 a packet)
    dt = t_b - t_a - ch * 2304
    assert np.abs(dt).max() <= 24 * 260 + 1000
    np.testing.assert_allclose(inten_b, np.rint(inten_a * 255) / 255, atol=1e-6)


def test_hdl64e_capture_decodes_with_the_calibration_of_our_unit(tmp_path: Path):
    """skyscan's hdl64e is the UT-Austin unit velodyne-decoder ships: the decoder's handling of its
    calibration (per-laser elevation, azimuth offset up to 4 degrees, distance correction up to
    1.4 m) must put our points back where we cast them, up to the format's steps and the firing
    order within a block, which skyscan does not model: the 32 lasers of a block fire in turn
    across the 48 us firing cycle, so laser ``l`` comes ``(l % 32) * 1.5`` us later, further round."""
    cal = yaml.safe_load((resources.files("velodyne_decoder.calibrations")
                          / "HDL-64E_S1-utexas.yml").read_text())
    lasers = sorted(cal["lasers"], key=lambda laser: laser["laser_id"])
    model = sensor_model("hdl64e")
    np.testing.assert_allclose(np.rad2deg([x["vert_correction"] for x in lasers]),
                               model.elevations_deg, atol=1e-4)
    cfg, _ = resolve("tiny")
    g = dataclasses.replace(cfg.groups[0], frames=2, scene=dataclasses.replace(cfg.groups[0].scene,
                                                                              ground=True))
    frames = list(generate_frames(g, np.random.SeedSequence(5)))
    path = tmp_path / "hdl64e.pcap"
    velodyne.write_pcap(path, velodyne.hdl64e_packets(
        frames, model.firing_rate_hz, g.sensor.rotation_hz,
        np.array([x["dist_correction"] for x in lasers])))
    velodyne.import_pcap(path, "hdl64e", tmp_path / "ds")
    decoded = list(skyscan.open(tmp_path / "ds")[0])
    assert len(decoded) == 2
    ring_a, t_a, xyz, _ = _capture_points(frames)
    ring_b, t_b, xyz_b, _ = _capture_points(decoded)
    assert len(ring_b) == len(ring_a) > 50_000
    # the decoder numbers rings by elevation; the import maps them back to the laser ids
    np.testing.assert_array_equal(ring_b, ring_a)
    r_a, r_b = np.linalg.norm(xyz, axis=1), np.linalg.norm(xyz_b, axis=1)
    assert np.abs(r_b - r_a).max() <= 1e-3 + 1e-5  # 2 mm steps, the distance correction undone
    el_a, el_b = np.arcsin(xyz[:, 2] / r_a), np.arcsin(xyz_b[:, 2] / r_b)
    assert np.abs(el_b - el_a).max() < np.deg2rad(1e-4)
    lag_deg = (ring_a % 32) * 1.5 * 360 * 10 / 1e6
    az_a, az_b = np.arctan2(xyz[:, 1], xyz[:, 0]), np.arctan2(xyz_b[:, 1], xyz_b[:, 0])
    daz = np.rad2deg((az_b - az_a + np.pi) % (2 * np.pi) - np.pi)
    # 0.01 degree steps twice (the packet's azimuth, the decoder's own), and 1.5 us is a round figure
    assert np.abs(daz + lag_deg).max() <= 0.015
    assert np.abs(lag_deg).max() > 0.16  # what skyscan leaves out is 10 times the tolerance


def test_velodyne_errors_are_clear(tmp_path: Path, capture):
    _, path = capture
    bad = tmp_path / "x.pcap"
    bad.write_bytes(b"\x0a\x0d\x0d\x0a" + bytes(60))  # pcapng
    with pytest.raises(FormatError, match="not a libpcap capture"):
        velodyne.import_pcap(bad, "vlp16", tmp_path / "a")
    with pytest.raises(ConfigError, match="unknown Velodyne model 'vlp99'"):
        velodyne.import_pcap(path, "vlp99", tmp_path / "b")
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def _record_offsets(data: bytes) -> list[int]:
    """Where each record of a little-endian classic pcap starts (its 16-byte header)."""
    out, off = [], 24
    while off < len(data):
        out.append(off)
        off += 16 + int.from_bytes(data[off + 8:off + 12], "little")
    return out


def test_a_capture_cut_short_is_refused_in_one_error_unless_allowed(capture, tmp_path: Path):
    _, path = capture
    data = path.read_bytes()
    offs = _record_offsets(data)
    # 24 header bytes, then per packet 16 record-header bytes and a 1248-byte frame (Ethernet 14,
    # IPv4 20, UDP 8, the 1206-byte payload)
    assert len(offs) == 225 and offs[-1] == 24 + 224 * (16 + 1248) and len(data) == offs[-1] + 1264
    cut = tmp_path / "cut.pcap"
    cut.write_bytes(data[:-100])
    with pytest.raises(FormatError) as e:
        velodyne.import_pcap(cut, "vlp16", tmp_path / "refused")
    assert str(e.value).startswith(f"{cut}: the capture is cut short: packet 225 at byte {offs[-1]} "
                                   "says 1248 bytes and 1148 follow its header.")
    assert "--allow-truncated" in str(e.value) and not (tmp_path / "refused").exists()
    cut.write_bytes(data[:offs[-1] + 10])  # inside the last record's header
    assert velodyne.scan_pcap(cut).problems() == [
        f"the capture is cut short: packet 225 at byte {offs[-1]} has 10 of its 16 header bytes"]
    assert velodyne.scan_pcap(path).problems() == [] and velodyne.scan_pcap(path).packets == 225
    cut.write_bytes(data[:-100])
    velodyne.import_pcap(cut, "vlp16", tmp_path / "allowed", allow_truncated=True)
    ds = skyscan.open(tmp_path / "allowed")
    assert len(list(ds[0])) == 3  # the last sweep, partial, is still a sweep
    limits = yaml.safe_load((tmp_path / "allowed" / "dataset.yaml").read_text())
    assert "Damaged capture, imported with --allow-truncated: the capture is cut short" in str(limits)


def test_packets_cut_to_the_snapshot_length_are_refused_too(capture, tmp_path: Path):
    _, path = capture
    data = bytearray(path.read_bytes())
    offs = _record_offsets(bytes(data))
    data[16:20] = (1000).to_bytes(4, "little")  # the file's snapshot length
    k = offs[100]  # packet 101 saved cut: 1000 of its 1248 bytes
    data[k + 8:k + 12] = (1000).to_bytes(4, "little")
    del data[k + 16 + 1000:k + 16 + 1248]
    snapped = tmp_path / "snapped.pcap"
    snapped.write_bytes(bytes(data))
    damage = velodyne.scan_pcap(snapped)
    assert damage.packets == 225 and damage.problems() == [
        "1 packet(s) of 1206 bytes or more were saved cut to the snapshot length 1000"]
    with pytest.raises(FormatError, match="saved cut to the snapshot length 1000"):
        velodyne.import_pcap(snapped, "vlp16", tmp_path / "refused")
    tiny = tmp_path / "tiny.pcap"
    tiny.write_bytes(bytes(data[:20]))
    with pytest.raises(FormatError, match=r"tiny.pcap: not a libpcap capture \(20 bytes, shorter than"):
        velodyne.import_pcap(tiny, "vlp16", tmp_path / "t")


def test_the_cli_refuses_a_cut_capture_in_one_line_and_takes_it_when_allowed(capture, tmp_path: Path,
                                                                          capsys):
    from skyscan.bench.cli import main

    _, path = capture
    cut = tmp_path / "cut.pcap"
    cut.write_bytes(path.read_bytes()[:-100])
    args = ["import", "velodyne", str(cut), "--model", "vlp16", "--out", str(tmp_path / "v")]
    assert main(args) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "the capture is cut short: packet 225" in err[0]
    assert not (tmp_path / "v").exists()
    assert main(args + ["--allow-truncated"]) == 0
    assert len(list(skyscan.open(tmp_path / "v")[0])) == 3
