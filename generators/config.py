"""The generator's typed config: the numbers a user sets. Presets are YAML files that set some of
them (``presets/*.yaml``), and a user YAML may override a preset. Every field is checked for meaning
when a config is loaded (the block at the end of this module).

Not every number of a dataset is a field. Constants in code: the sensor models' geometry
(``sensors.py``); the materials' reflectivity ranges and the shapes' proportions (``meshes.py``);
the ground's reflectivity, 0.2 (``raycast.GROUND_REFLECTIVITY``); and the shape of the scenarios'
motion (``scenarios.py``, ``motion.py``): flights simulated in steps of ``FLIGHT_STEP_S`` with a
ground clearance of ``GROUND_CLEARANCE_M``, a start heading off the tangent for ``linear`` and
``maneuver``, crossing headings 0.1 rad off their even spread, the canopy 0.1 rad off the mount's
yaw, a canopy pass at 72.5 % of the tree's height (the canopy's centre), a range sweep 0.1 m (s.d.)
off the sensor's height, and the confusers' shapes and flapping cycles (``confusers.py``,
``birds.py``). Changing any of them changes the generator's
output, and so calls for a new ``dataset_version``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from skyscan.config import at_least, between, members_of, optional, ordered, positive, probability, \
    register_checks, safe_name

from .meshes import PRIMITIVE_KINDS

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
class BeamConfig:
    """The beam's footprint and which returns a firing reports.

    ``divergence_mrad`` > 0 gives every beam a footprint (full angle; the HDL-64E's is about 2 mrad,
    4 cm at 20 m) sampled by ``subrays`` sub-rays spread over it with a Gaussian energy profile
    (1/e^2 at the footprint's edge). Sub-ray hits less than ``echo_separation_m`` apart in range
    merge into one echo, whose range is their energy-weighted mean and whose strength is the
    footprint's energy on them (albedo x cos(incidence) x weight): a beam half on a drone's arm
    returns half the energy, and an edge between two near surfaces a mixed range. 0 (the default)
    casts one ray per firing. ``returns``: ``strongest`` reports each firing's strongest echo;
    ``dual`` also its last (or, when the strongest is the last, its second strongest), as the
    HDL-64E and VLP-16 dual-return modes do; a second echo needs a footprint, so divergence > 0.
    """

    divergence_mrad: float = 0.0
    subrays: int = 4
    returns: Literal["strongest", "dual"] = "strongest"
    echo_separation_m: float = 0.75

    def __post_init__(self) -> None:
        if not 0.0 <= self.divergence_mrad <= 50.0:
            raise ValueError(f"divergence_mrad must be in [0, 50], got {self.divergence_mrad}")
        if not 1 <= self.subrays <= 256:
            raise ValueError(f"subrays must be in [1, 256], got {self.subrays}")
        if not self.echo_separation_m > 0:
            raise ValueError(f"echo_separation_m must be > 0, got {self.echo_separation_m}")


@dataclass(frozen=True)
class SensorConfig:
    """Which sensor, how fast it spins, where it stands, its noise and its beam.

    ``min_range_m`` / ``max_range_m`` of None take the model's own (HDL-64E: 0.9-120 m).
    """

    model: SensorName = "hdl64e"
    rotation_hz: float = 10.0
    min_range_m: float | None = None
    max_range_m: float | None = None
    mount: MountConfig = field(default_factory=MountConfig)
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    beam: BeamConfig = field(default_factory=BeamConfig)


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
    A share ``dark_drone_fraction`` of the drones is made of the dark material (matte black, carbon:
    ``meshes.REFLECTIVITY["drone_dark"]``), which fades out of the detection model at a shorter
    range.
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
    dark_drone_fraction: float = 0.0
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
    sensor). ``drones``: how many drones cross (``crossing``). ``canopy_offset``: how far from the
    trunk axis the straight path passes (on the far side of the tree from the sensor), as a
    fraction of the canopy's radius: 0 goes through the trunk, 1 grazes the canopy's outline; the
    default 0.3-0.7 crosses the outer half of the canopy, among the leaves.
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


# ---- what each field may hold, checked when a config is loaded (skyscan.config.from_dict) ----

#: A dataset's manifest lists every sequence and is read whole on every open (a 100 000-sequence
#: manifest takes seconds to read); more is refused rather than planned for minutes.
MAX_SEQUENCES = 100_000
#: The layout sweeps every frame time of a sequence for the bounds of its movers.
MAX_FRAMES = 1_000_000


def _range_limits(s: SensorConfig) -> tuple[str, str] | None:
    from .sensors import sensor_model  # sensors imports this module

    model = sensor_model(s.model)
    lo = model.min_range_m if s.min_range_m is None else s.min_range_m
    hi = model.max_range_m if s.max_range_m is None else s.max_range_m
    if lo >= hi:
        return ("min_range_m", f"({lo:g} m) must be below max_range_m ({hi:g} m"
                + (f", the {s.model}'s own" if s.max_range_m is None else "") + ")")
    return None


def _spin_rate(v: float) -> str | None:
    # a sweep holds rotation period x firing rate steps: 1e-6 Hz asked NumPy for 153 GiB
    return None if 1.0 <= v <= 50.0 else ("must be in [1, 50] Hz (spinning LiDARs turn at 5-20 Hz, and "
                                           "a sweep's firing steps grow as the rate falls)")


def _fits_the_field(s: SceneConfig) -> tuple[str, str] | None:
    # the farthest point of the field from the sensor is a corner, half a diagonal away
    if s.sensor_clearance_m >= s.field_size_m / 2 * 2**0.5:
        return ("sensor_clearance_m", f"({s.sensor_clearance_m:g} m) leaves no room in a "
                f"{s.field_size_m:g} m field: nothing can be placed; lower it or enlarge field_size_m")
    return None


def _sequence_count(c: GeneratorConfig) -> tuple[str, str] | None:
    n = sum(g.count for g in c.groups)
    if c.groups and n == 0:
        return ("groups", "ask for no sequences (every count is 0): the dataset would be empty")
    if n > MAX_SEQUENCES:
        return ("groups", f"ask for {n} sequences; a dataset holds at most {MAX_SEQUENCES} (its "
                "manifest lists every one and is read whole on every open): split them over "
                "several datasets, or use fewer, longer sequences")
    return None


_size = ordered(positive)
_count = ordered(at_least(0))
register_checks(MountConfig, height_m=at_least(0))
register_checks(NoiseConfig, range_sigma_m=at_least(0), per_laser_bias_sigma_m=at_least(0),
                detect_reflectivity=between(1e-6, 1.0), detect_range_m=positive,
                detect_sharpness=positive, base_dropout=probability, attenuation_per_m=at_least(0),
                intensity_sigma=at_least(0))
register_checks(SensorConfig, _range_limits, rotation_hz=_spin_rate,
                min_range_m=optional(at_least(0)), max_range_m=optional(positive))
register_checks(SceneConfig, _fits_the_field, field_size_m=positive, sensor_clearance_m=at_least(0),
                trees=_count, primitives=_count, drones=_count,
                primitive_kinds=members_of(PRIMITIVE_KINDS), primitive_size_m=_size,
                tree_height_m=_size, canopy_radius_m=_size, leaf_density_per_m3=_size,
                leaf_size_m=positive, tree_pool_size=at_least(0), tree_pool_seed=at_least(0),
                drone_altitude_m=ordered(at_least(0)), drone_span_m=_size,
                hexacopter_fraction=probability, drone_pool_size=at_least(0),
                drone_pool_seed=at_least(0), margin_m=at_least(0), max_tries=at_least(1),
                dark_drone_fraction=probability, payload_fraction=probability,
                landing_gear_fraction=probability, drone_tilt_deg=ordered(at_least(0)))
register_checks(MotionConfig, speed_mps=ordered(at_least(0)), range_m=_size,
                altitude_m=optional(ordered(at_least(0))), drones=ordered(at_least(1)),
                crossing_altitude_gap_m=at_least(0), canopy_offset=ordered(at_least(0)),
                turn_rate_dps=ordered(at_least(0)), ou_theta_per_s=at_least(0),
                ou_sigma_mps=at_least(0), ou_sigma_climb_mps=at_least(0),
                altitude_reversion_per_s=at_least(0), turn_accel_mps2=positive,
                brake_accel_mps2=positive, max_accel_mps2=positive, climb_mps=ordered(at_least(0)))
register_checks(GroupConfig, name=safe_name, count=at_least(0), frames=between(1, MAX_FRAMES))
register_checks(GeneratorConfig, _sequence_count, seed=at_least(0), train_fraction=probability)

