"""The generator's typed config. Every number of a dataset is a field here; presets are YAML files
that set some of them (``presets/*.yaml``), and a user YAML may override a preset.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

#: Added to the tree and drone pool seeds of test sequences when ``disjoint_pools`` is on.
TEST_POOL_SEED_OFFSET = 1_000_003

SensorName = Literal["hdl64e", "vlp16", "os128", "dome64"]
Scenario = Literal["static", "linear", "maneuver", "canopy_pass", "crossing", "range_sweep"]


@dataclass(frozen=True)
class MountConfig:
    """Sensor pose in the world: the ground is z = 0, the sensor at (0, 0, height_m).

    ``pitch_deg`` > 0 tilts the sensor's forward (+x) axis up; roll about +x, yaw about +z.
    """

    height_m: float = 1.8
    roll_deg: float = 0.0
    pitch_deg: float = 0.0
    yaw_deg: float = 0.0


@dataclass(frozen=True)
class NoiseConfig:
    """Range noise, dropout and intensity.

    Range noise is Gaussian along the ray (``range_sigma_m``) plus an optional fixed bias per laser
    drawn once per sequence (``per_laser_bias_sigma_m``). A return's detection probability is
    ``1 / (1 + (q0 / q) ** detect_sharpness)`` with ``q = reflectivity * cos(incidence) / range**2``
    and ``q0`` such that a target of ``detect_reflectivity`` seen head-on is detected with
    probability 1/2 at ``detect_range_m`` (HDL-64E: 10 % targets to about 50 m, 80 % to 120 m);
    ``base_dropout`` drops any return with that probability besides. The intensity is the apparent
    reflectivity ``reflectivity * cos(incidence) * exp(-2 attenuation_per_m * range)`` with
    multiplicative Gaussian noise ``intensity_sigma``.
    """

    range_sigma_m: float = 0.02
    per_laser_bias_sigma_m: float = 0.0
    dropout: bool = True
    detect_reflectivity: float = 0.10
    detect_range_m: float = 50.0
    detect_sharpness: float = 4.0
    base_dropout: float = 0.0
    attenuation_per_m: float = 0.002
    intensity_sigma: float = 0.03


@dataclass(frozen=True)
class SensorConfig:
    """Which sensor, how fast it spins, where it stands, and its noise.

    ``min_range_m`` / ``max_range_m`` of None take the model's own (HDL-64E: 0.9-120 m).
    """

    model: SensorName = "hdl64e"
    rotation_hz: float = 10.0
    min_range_m: float | None = None
    max_range_m: float | None = None
    mount: MountConfig = field(default_factory=MountConfig)
    noise: NoiseConfig = field(default_factory=NoiseConfig)


@dataclass(frozen=True)
class SceneConfig:
    """The random layout: counts are inclusive (min, max) ranges, sizes and heights in metres.

    Objects are placed uniformly over a square field of ``field_size_m`` centred on the sensor,
    outside ``sensor_clearance_m`` of it, with no two objects' world bounds closer than ``margin_m``;
    a layout that cannot be placed in ``max_tries`` draws per object fails with an error.
    Drone altitudes are above the ground. Trees are drawn from a pool of ``tree_pool_size`` trees
    (each from the tree ranges, seeded by ``tree_pool_seed``) and placed with a random yaw, so that
    each tree's mesh and ray-casting structure is built once per worker; 0 makes every tree unique.
    Drones likewise come from a pool of ``drone_pool_size`` unit-span airframes (quad and hexa), each
    scaled to a span drawn from ``drone_span_m``.
    """

    field_size_m: float = 50.0
    sensor_clearance_m: float = 3.0
    trees: tuple[int, int] = (1, 3)
    primitives: tuple[int, int] = (1, 3)
    drones: tuple[int, int] = (1, 2)
    primitive_kinds: tuple[str, ...] = ("cube", "cylinder", "prism", "pyramid", "torus", "sphere")
    primitive_size_m: tuple[float, float] = (0.6, 3.0)
    tree_height_m: tuple[float, float] = (4.0, 12.0)
    canopy_radius_m: tuple[float, float] = (1.2, 3.0)
    leaf_density_per_m3: tuple[float, float] = (60.0, 160.0)
    leaf_size_m: float = 0.15
    tree_pool_size: int = 64
    tree_pool_seed: int = 0
    drone_altitude_m: tuple[float, float] = (0.5, 12.5)
    drone_span_m: tuple[float, float] = (0.3, 1.2)
    hexacopter_fraction: float = 0.3
    drone_pool_size: int = 64
    drone_pool_seed: int = 0
    margin_m: float = 0.5
    ground: bool = False
    max_tries: int = 200


@dataclass(frozen=True)
class MotionConfig:
    """How the drones of a scenario move.

    ``speed_mps``: horizontal speed range. ``range_m``: distance from the sensor of the scenario's
    event (the canopy, the crossing point, the sweep's start). ``altitude_m``: None = the scene's
    drone altitudes (``canopy_pass`` flies at canopy centre height, ``range_sweep`` level with the
    sensor). ``drones``: how many drones cross (``crossing``). ``canopy_offset``: where the path
    cuts the canopy, as a fraction of its radius from the trunk axis (0.6-0.9 = the edge).
    Flights (``linear``, ``maneuver``) stay inside the field and their altitude band at every
    instant (:mod:`skyscan.generators.motion`): ``linear`` is nearly constant velocity, its
    deviation from the mean an Ornstein-Uhlenbeck process reverting at ``ou_theta_per_s`` with a
    stationary standard deviation of ``ou_sigma_mps`` per horizontal axis (``ou_sigma_climb_mps``
    vertically) and its altitude reverting to the start at ``altitude_reversion_per_s``; at the
    field's edge it turns back at ``turn_accel_mps2``. ``maneuver`` climbs at ``climb_mps``.
    Either brakes at ``brake_accel_mps2`` (horizontal; half that vertically) where it must, and
    accelerates at no more than ``max_accel_mps2`` per axis.
    """

    speed_mps: tuple[float, float] = (4.0, 12.0)
    range_m: tuple[float, float] = (10.0, 25.0)
    altitude_m: tuple[float, float] | None = None
    drones: tuple[int, int] = (2, 3)
    crossing_altitude_gap_m: float = 1.2
    canopy_offset: tuple[float, float] = (0.3, 0.7)
    turn_rate_dps: tuple[float, float] = (20.0, 60.0)
    ou_theta_per_s: float = 0.5
    ou_sigma_mps: float = 0.3
    ou_sigma_climb_mps: float = 0.1
    altitude_reversion_per_s: float = 0.3
    turn_accel_mps2: float = 3.0
    brake_accel_mps2: float = 6.0
    max_accel_mps2: float = 8.0
    climb_mps: tuple[float, float] = (0.5, 1.5)


@dataclass(frozen=True)
class GroupConfig:
    """A group of sequences of one scenario.

    ``sensor`` and ``scene`` given here are merged over the dataset's, key by key.
    ``background``: whether the random layout (trees, primitives, other drones) fills the scene
    around the scenario's own objects. ``split``: ``auto`` splits the group train/test by the
    dataset's ``train_fraction``.
    """

    name: str
    scenario: Scenario = "static"
    count: int = 1
    frames: int = 1
    background: bool = True
    split: Literal["auto", "train", "test"] = "auto"
    motion: MotionConfig = field(default_factory=MotionConfig)
    sensor: SensorConfig = field(default_factory=SensorConfig)
    scene: SceneConfig = field(default_factory=SceneConfig)

    def __post_init__(self) -> None:
        if self.count < 0 or self.frames < 1:
            raise ValueError(f"group {self.name!r}: count must be >= 0 and frames >= 1")


@dataclass(frozen=True)
class GeneratorConfig:
    """A whole dataset: its name, root seed, split and groups of sequences.

    ``disjoint_pools``: the test split draws its trees and drones from pools of their own (seeds
    offset by :data:`TEST_POOL_SEED_OFFSET`), so that no tree or airframe of a test scene was
    seen in training.
    """

    name: str = "skyscan"
    dataset_version: str = "1"
    description: str = ""
    seed: int = 0
    train_fraction: float = 0.8
    disjoint_pools: bool = True
    groups: tuple[GroupConfig, ...] = ()

    def __post_init__(self) -> None:
        if not 0.0 <= self.train_fraction <= 1.0:
            raise ValueError(f"train_fraction must be in [0, 1], got {self.train_fraction}")
        names = [g.name for g in self.groups]
        if len(set(names)) != len(names):
            raise ValueError(f"group names must be unique, got {names}")
