"""Velodyne PCAP captures in (with ``velodyne-decoder`` and its real calibrations), and out.

Import decodes every sweep of a capture into one unlabelled sequence (:mod:`.recording`).

Export (:func:`vlp16_packets`, :func:`hdl64e_packets`, :func:`write_pcap`) writes a generated
``vlp16`` (or ``hdl64e``) sequence as the sensor's UDP data packets, in the format of the VLP-16 User Manual (section 9, "Data Packet
Format"): 1206 bytes = 12 data blocks of 100 bytes (flag ``0xFFEE``, azimuth in 0.01 degree,
2 firing sequences x 16 channels of distance (uint16, 2 mm) and reflectivity (uint8)), a uint32
timestamp in microseconds past the hour, return mode ``0x37`` (strongest) and product id ``0x22``
(VLP-16); each packet in an Ethernet/IPv4/UDP frame to port 2368 of a classic libpcap file. Channel
``c`` of a firing sequence is the laser at elevation ``-15 + c`` degrees for even ``c`` and ``c``
degrees for odd ``c``; the azimuth is clockwise seen from above, so it is the negative of skyscan's
counter-clockwise one.
"""

from __future__ import annotations

import mmap
import struct
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from skyscan.errors import ConfigError, FormatError
from skyscan.frame import Frame

from .models import MODELS
from .recording import sequence_id, unlabelled_points, write_recording

PACKET_BYTES = 1206
DISTANCE_UNIT_M = 0.002  # of the VLP-16 and the HDL-64E
VLP16_FIRING_US = 2.304  # between two channels of a firing sequence
VLP16_SEQUENCE_US = 55.296  # one firing sequence (16 firings and a recharge)
#: packet channel of each skyscan ``vlp16`` ring (rings are numbered from the lowest elevation)
VLP16_CHANNEL_OF_RING = np.array([2 * r if r < 8 else 2 * r - 15 for r in range(16)])

_BLOCK = np.dtype([("flag", "<u2"), ("azimuth", "<u2"),
                   ("returns", [("distance", "<u2"), ("reflectivity", "u1")], (32,))])
_TAIL = struct.Struct("<IBB")  # timestamp us past the hour, return mode, product id


def vlp16_packets(frames: list[Frame], firing_rate_hz: float,
                  rotation_hz: float) -> Iterator[tuple[int, bytes]]:
    """(time ns, payload) of the data packets of a generated ``vlp16`` sequence.

    Each frame's firing step ``k`` (from the points' ``t_offset_ns``) fills firing sequence
    ``k % 2`` of block ``k // 2``; a block's azimuth is its first step's, ``k * 360 rotation_hz /
    firing_rate_hz`` degrees clockwise (skyscan's head turns clockwise from azimuth 0). Channels
    without a return have distance 0, as the sensor sends them.
    """
    period_ns = 1e9 / firing_rate_hz
    step_deg = 360.0 * rotation_hz / firing_rate_hz
    for frame in frames:
        step = np.rint(frame.points.t_offset_ns / period_ns).astype(np.int64)
        steps = int(round(firing_rate_hz / rotation_hz))
        steps += (-steps) % 24  # whole packets
        rng = np.linalg.norm(frame.points.xyz.astype(np.float64), axis=1)
        dist = np.zeros((steps, 16), np.uint16)
        refl = np.zeros((steps, 16), np.uint8)
        ch = VLP16_CHANNEL_OF_RING[frame.points.ring]
        dist[step, ch] = np.rint(rng / DISTANCE_UNIT_M).astype(np.uint16)
        refl[step, ch] = np.rint(np.clip(frame.points.intensity, 0, 1) * 255).astype(np.uint8)
        blocks = np.zeros(steps // 2, _BLOCK)
        blocks["flag"] = 0xEEFF
        blocks["azimuth"] = np.rint(np.arange(0, steps, 2) * step_deg * 100).astype(np.int64) % 36000
        blocks["returns"]["distance"] = dist.reshape(-1, 32)
        blocks["returns"]["reflectivity"] = refl.reshape(-1, 32)
        for p in range(len(blocks) // 12):
            t_ns = frame.timestamp_ns + int(round(p * 24 * period_ns))
            tail = _TAIL.pack((t_ns // 1000) % 3_600_000_000, 0x37, 0x22)
            yield t_ns, blocks[12 * p:12 * p + 12].tobytes() + tail


def hdl64e_packets(frames: list[Frame], firing_rate_hz: float, rotation_hz: float,
                   distance_correction_m: np.ndarray) -> Iterator[tuple[int, bytes]]:
    """(time ns, payload) of the data packets of a generated ``hdl64e`` sequence.

    The HDL-64E S2 format: each firing step is an upper block (flag ``0xEEFF``, lasers 0-31) and
    a lower block (``0xDDFF``, lasers 32-63) at the same azimuth, 6 steps a packet; the distance
    sent is the range less the calibration's per-laser ``dist_correction``, which the decoder
    adds back. ``skyscan.generators``' ring is the calibration's laser id.
    """
    period_ns = 1e9 / firing_rate_hz
    step_deg = 360.0 * rotation_hz / firing_rate_hz
    for frame in frames:
        step = np.rint(frame.points.t_offset_ns / period_ns).astype(np.int64)
        steps = int(np.floor(firing_rate_hz / rotation_hz + 1e-9))
        steps += (-steps) % 6
        laser = frame.points.ring
        rng = np.linalg.norm(frame.points.xyz.astype(np.float64), axis=1)
        dist = np.zeros((steps, 64), np.uint16)
        refl = np.zeros((steps, 64), np.uint8)
        dist[step, laser] = np.rint((rng - distance_correction_m[laser]) / DISTANCE_UNIT_M)
        refl[step, laser] = np.rint(np.clip(frame.points.intensity, 0, 1) * 255).astype(np.uint8)
        blocks = np.zeros((steps, 2), _BLOCK)
        blocks["flag"] = (0xEEFF, 0xDDFF)
        blocks["azimuth"] = (np.rint(np.arange(steps) * step_deg * 100).astype(np.int64) % 36000)[:, None]
        blocks["returns"]["distance"] = dist.reshape(steps, 2, 32)
        blocks["returns"]["reflectivity"] = refl.reshape(steps, 2, 32)
        blocks = blocks.reshape(-1)
        for p in range(len(blocks) // 12):
            t_ns = frame.timestamp_ns + int(round(p * 6 * period_ns))
            tail = _TAIL.pack((t_ns // 1000) % 3_600_000_000, ord("H"), 0)  # status: hour 0
            yield t_ns, blocks[12 * p:12 * p + 12].tobytes() + tail


def write_pcap(path: Path, packets: Iterator[tuple[int, bytes]], port: int = 2368) -> int:
    """Write UDP payloads as a classic libpcap file (Ethernet, IPv4 192.168.1.201 -> broadcast)."""
    n = 0
    with open(path, "wb") as f:
        f.write(struct.pack("<IHHiIII", 0xA1B2C3D4, 2, 4, 0, 0, 65535, 1))
        for t_ns, payload in packets:
            udp = struct.pack(">HHHH", port, port, 8 + len(payload), 0) + payload
            ip = bytearray(struct.pack(">BBHHHBBH4s4s", 0x45, 0, 20 + len(udp), n & 0xFFFF, 0x4000,
                                       64, 17, 0, bytes([192, 168, 1, 201]), bytes([255] * 4)))
            words = struct.unpack(">10H", ip)
            s = sum(words)
            s = (s & 0xFFFF) + (s >> 16)
            ip[10:12] = struct.pack(">H", ~((s & 0xFFFF) + (s >> 16)) & 0xFFFF)
            eth = bytes([255] * 6) + bytes([0x60, 0x76, 0x88, 0, 0, 1]) + b"\x08\x00"
            frame = eth + bytes(ip) + udp
            f.write(struct.pack("<IIII", t_ns // 1_000_000_000, (t_ns // 1000) % 1_000_000,
                                len(frame), len(frame)))
            f.write(frame)
            n += 1
    return n


#: the four libpcap magics: byte order (of every header field) and microsecond or nanosecond stamps
_PCAP_ORDER = {b"\xd4\xc3\xb2\xa1": "<", b"\xa1\xb2\xc3\xd4": ">", b"\x4d\x3c\xb2\xa1": "<",
               b"\xa1\xb2\x3c\x4d": ">"}


@dataclass(frozen=True)
class PcapDamage:
    """What a walk of a capture's record headers found wrong (nothing: :meth:`problems` is empty).

    ``cut_at``: the byte offset of a last record that does not fit in the file (a capture cut
    short, e.g. copied while being written), with ``cut_packet`` its number from 1, ``cut_says``
    the length its header gives and ``cut_left`` the bytes left after its header. ``snapped``: how
    many packets that could have held a data packet (1206 bytes or more on the wire) were saved
    cut to the capture's snapshot length ``snaplen``.
    """

    packets: int
    cut_at: int | None = None
    cut_packet: int = 0
    cut_says: int = 0
    cut_left: int = 0
    snapped: int = 0
    snaplen: int = 0

    def problems(self) -> list[str]:
        out = []
        if self.cut_at is not None:
            out.append(f"the capture is cut short: packet {self.cut_packet} at byte {self.cut_at} "
                       + (f"says {self.cut_says} bytes and {self.cut_left} follow its header"
                          if self.cut_says else f"has {self.cut_left} of its 16 header bytes"))
        if self.snapped:
            out.append(f"{self.snapped} packet(s) of 1206 bytes or more were saved cut to the "
                       f"snapshot length {self.snaplen}")
        return out


def scan_pcap(pcap: Path) -> PcapDamage:
    """Walk the record headers of a classic libpcap file; :class:`FormatError` for a file that is
    not one."""
    with open(pcap, "rb") as f:
        head = f.read(24)
        if head[:4] not in _PCAP_ORDER:
            raise FormatError(f"{pcap}: not a libpcap capture (no pcap magic; pcapng is not read: "
                              "convert it with editcap -F pcap)")
        size = f.seek(0, 2)
        if size < 24:
            raise FormatError(f"{pcap}: not a libpcap capture ({size} bytes, shorter than the "
                              "24-byte file header)")
        with mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as m:
            order = _PCAP_ORDER[head[:4]]
            snaplen = struct.unpack_from(order + "I", m, 16)[0]
            record = struct.Struct(order + "8xII")
            off, n, snapped = 24, 0, 0
            while off < size:
                if off + 16 > size:
                    return PcapDamage(n, off, n + 1, 0, size - off, snapped, snaplen)
                incl, orig = record.unpack_from(m, off)
                if off + 16 + incl > size:
                    return PcapDamage(n, off, n + 1, incl, size - off - 16, snapped, snaplen)
                if incl < orig and orig >= PACKET_BYTES:
                    snapped += 1
                off += 16 + incl
                n += 1
    return PcapDamage(n, snapped=snapped, snaplen=snaplen)


def _config(model: str, calibration: Path | None):
    import velodyne_decoder as vd

    if model not in MODELS:
        raise ConfigError(f"unknown Velodyne model {model!r}; known: {', '.join(MODELS)}")
    name, bundled = MODELS[model]
    cfg = vd.Config(model=getattr(vd.Model, name))
    if calibration is not None:
        if not Path(calibration).is_file():
            raise ConfigError(f"--calibration {calibration}: no such file")
        try:
            cfg.calibration = vd.Calibration.read(str(calibration))
        except RuntimeError as e:  # yaml-cpp's or the decoder's own complaint
            raise ConfigError(f"--calibration {calibration}: not a velodyne_pointcloud calibration "
                              f"({e})") from None
    elif bundled is not None:
        cfg.calibration = vd.get_bundled_calibration(bundled)
    return cfg


def _laser_of_ring(model: str, cfg) -> np.ndarray | None:
    """For the HDL-64E: the calibration's laser id of each of the decoder's rings.

    The decoder numbers rings from the lowest beam up; skyscan's ``hdl64e`` (and
    :data:`skyscan.frame.POINT_FIELDS`) number them by the calibration's laser id. None where the
    two agree (skyscan's ``vlp16`` numbers from the lowest beam too) or no calibration file is
    known (``hdl64e-s3`` reading its calibration from the capture).
    """
    if not model.startswith("hdl64e") or cfg.calibration is None:
        return None
    lasers = yaml.safe_load(cfg.calibration.to_string())["lasers"]
    elevation = {int(x["laser_id"]): float(x["vert_correction"]) for x in lasers}
    return np.array(sorted(elevation, key=lambda laser: (elevation[laser], laser)), np.uint16)


def iter_pcap_frames(pcap: Path, model: str, calibration: Path | None = None) -> Iterator[Frame]:
    """The sweeps of a Velodyne capture as frames (sensor frame, identity pose).

    A frame's timestamp is the capture time of its first packet, to the microsecond; each point's
    ``t_offset_ns`` is the decoder's firing time after it, which includes the per-firing timing of
    the model (the decoder also applies the calibration's per-laser corrections); ``ring`` follows
    skyscan's numbering for the model (:func:`_laser_of_ring`).
    """
    import velodyne_decoder as vd

    cfg = _config(model, calibration)
    cfg.timestamp_first_packet = True
    laser_of_ring = _laser_of_ring(model, cfg)
    try:
        for stamp, pts in vd.read_pcap(str(pcap), cfg):
            t = np.rint(pts[:, vd.PointField.time].astype(np.float64) * 1e9)
            ring = pts[:, vd.PointField.ring].astype(np.int64)
            if laser_of_ring is not None:
                ring = laser_of_ring[ring]
            yield Frame(timestamp_ns=int(round(stamp.host * 1e6)) * 1000, sensor_pose=np.eye(4),
                        points=unlabelled_points(pts[:, :3], pts[:, vd.PointField.intensity] / 255.0,
                                                 ring, np.clip(t, 0, None)))
    except (ValueError, RuntimeError, OSError) as e:
        raise FormatError(f"{pcap}: not a readable Velodyne capture for model {model} ({e})") from None


def import_pcap(pcap: Path, model: str, out: Path, calibration: Path | None = None,
                on_sequence: Callable[[str], None] | None = None, overwrite: bool = False,
                allow_truncated: bool = False):
    """``skyscan import velodyne``: every sweep of ``pcap`` as one unlabelled sequence.

    A damaged capture (cut short, or packets cut to the snapshot length; :func:`scan_pcap`) is
    refused unless ``allow_truncated``: then its complete packets are imported and the datasheet
    says what was lost."""
    pcap = Path(pcap)
    if not pcap.is_file():
        raise FormatError(f"{pcap}: no such file")
    damage = scan_pcap(pcap).problems()  # a file that is not a capture fails first
    _config(model, calibration)  # an unknown model fails before anything is written
    if damage and not allow_truncated:
        raise FormatError(f"{pcap}: {'; '.join(damage)}. The sweeps there would be imported "
                          "partial; --allow-truncated imports the complete packets and says so in "
                          "the datasheet")
    frames = iter_pcap_frames(pcap, model, calibration)
    first = next(frames, None)
    if first is None:
        raise FormatError(f"{pcap}: no {model} sweep decoded (no 1206-byte Velodyne data packets)")
    datasheet = {
        "what": f"A real recording: the sweeps of the Velodyne {model} capture {pcap.name}.",
        "how": "Imported by skyscan import velodyne (velodyne-decoder, its calibration for the model"
               + (f", {calibration}" if calibration else "") + ").",
        "limits": "Unlabelled (instance and class_id are 0, no object labels); sensor pose is the "
                  "identity (the capture has none); intensity is the reflectivity byte / 255."
                  + "".join(f" Damaged capture, imported with --allow-truncated: {d}; the sweeps "
                            "there are partial." for d in damage),
    }

    def sweeps() -> Iterator[Frame]:
        yield first
        yield from frames

    source = {"format": "velodyne-pcap", "source": str(pcap), "model": model,
              "calibration": str(calibration) if calibration else "", "damage": damage}
    return write_recording(out, [(sequence_id(pcap.stem), sweeps())], source=source, sensor=model,
                           generator="skyscan.bench.interop.velodyne", datasheet=datasheet,
                           on_sequence=on_sequence, overwrite=overwrite)
