"""The generator's typed config. Every number of a dataset is a field here; presets are YAML files
that set some of them (``presets/*.yaml``), and a user YAML may override a preset.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

#: Added to the tree and drone pool seeds of test sequences when ``disjoint_pools`` is on.
TEST_POOL_SEED_OFFSET = 1_000_003

SensorName = Literal["hdl64e", "vlp16", "os128", "dome64"]
Airframe = Literal["quadcopter", "hexacopter", "octocopter", "fixed_wing", "vtol"]
MountedKind = Literal["pole_top", "sign", "lamp_head"]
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
class ConfuserConfig:
    """Drone-sized things that are not drones (``confusers.py``); counts are inclusive (min, max)
    per scene, all off by default.

    ``birds`` fly at ``bird_altitude_m`` and ``bird_speed_mps``, a ``gliding_fraction`` of them
    circling on still wings, the rest flapping; wingspans from ``bird_span_m``, airframes of the
    body and wings from a pool of ``pool_size`` (seeded by ``pool_seed``); a gliding bird banks by
    an angle from ``bank_deg`` (the wings rolled about the body's axis). ``balloons`` drift at
    ``balloon_drift_mps``. ``mounted``: pole tops, signs and lamp heads (``mounted_kinds``) of
    ``mounted_size_m`` on poles whose top is at ``mounted_height_m``; the pole is an object of its
    own (class ``pole``). ``branches``: loose branches hanging at the edge of a tree's canopy (or in
    the air where the scene has no tree). In sequences of several frames, birds and balloons keep
    within ``keep_within_m`` of the sensor (horizontally).
    """

    birds: tuple[int, int] = (0, 0)
    bird_span_m: tuple[float, float] = (0.3, 1.6)
    bird_altitude_m: tuple[float, float] = (1.0, 12.5)
    bird_speed_mps: tuple[float, float] = (5.0, 15.0)
    gliding_fraction: float = 0.3
    bank_deg: tuple[float, float] = (0.0, 25.0)
    balloons: tuple[int, int] = (0, 0)
    balloon_diameter_m: tuple[float, float] = (0.3, 1.0)
    balloon_altitude_m: tuple[float, float] = (1.0, 12.5)
    balloon_drift_mps: tuple[float, float] = (0.0, 3.0)
    mounted: tuple[int, int] = (0, 0)
    mounted_kinds: tuple[MountedKind, ...] = ("pole_top", "sign", "lamp_head")
    mounted_size_m: tuple[float, float] = (0.4, 1.6)
    mounted_height_m: tuple[float, float] = (2.0, 8.0)
    branches: tuple[int, int] = (0, 0)
    branch_length_m: tuple[float, float] = (0.5, 2.0)
    keep_within_m: float = 25.0
    pool_size: int = 64
    pool_seed: int = 0

    def __post_init__(self) -> None:
        for name in ("birds", "balloons", "mounted", "branches"):
            lo, hi = getattr(self, name)
            if not 0 <= lo <= hi:
                raise ValueError(f"{name} must be a range 0 <= min <= max, got {[lo, hi]}")
        if not 0.0 <= self.gliding_fraction <= 1.0:
            raise ValueError(f"gliding_fraction must be in [0, 1], got {self.gliding_fraction}")
        if self.mounted[1] > 0 and not self.mounted_kinds:
            raise ValueError("mounted_kinds is empty but mounted asks for some")
        if self.pool_size < 1:
            raise ValueError(f"pool_size must be >= 1, got {self.pool_size}")

    @property
    def any(self) -> bool:
        """Whether a scene can have any confuser at all."""
        return any(n[1] > 0 for n in (self.birds, self.balloons, self.mounted, self.branches))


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
    scaled to a span drawn from ``drone_span_m``; with ``airframes`` given, the pool draws from
    those kinds instead (``airframes.py``: quadcopter, hexacopter, octocopter, fixed_wing, vtol;
    repeat a kind to weight it), a ``payload_fraction`` of them with a payload and a
    ``landing_gear_fraction`` with landing gear, each held at a flight attitude: tilted by an angle
    from ``drone_tilt_deg`` about a random horizontal axis (a drone holding station in wind, or
    banking). ``confusers``: birds, balloons and clutter.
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
    airframes: tuple[Airframe, ...] = ()
    payload_fraction: float = 0.0
    landing_gear_fraction: float = 0.0
    drone_tilt_deg: tuple[float, float] = (0.0, 0.0)
    confusers: ConfuserConfig = field(default_factory=ConfuserConfig)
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
    ``jitter_mps2``: the random accelerations that make "nearly constant" velocity.
    """

    speed_mps: tuple[float, float] = (4.0, 12.0)
    range_m: tuple[float, float] = (10.0, 25.0)
    altitude_m: tuple[float, float] | None = None
    drones: tuple[int, int] = (2, 3)
    crossing_altitude_gap_m: float = 1.2
    canopy_offset: tuple[float, float] = (0.3, 0.7)
    turn_rate_dps: tuple[float, float] = (20.0, 60.0)
    jitter_mps2: float = 0.3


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
