"""Birds: a body and two wings, each a rigid part, the wings flapping about the shoulders.

A bird is three scene objects with one track id (see :class:`~.scene.SceneObject`): the body
(head, torso and tail, carrying the label) and a left and a right wing, each posed at time t by a
:class:`WingBeat` in the body's frame, so that the ray caster sees every wing where it is when each
ray fires. Body frame: +x forward, +y to the left, +z up, origin at the shoulders' midpoint; built at
unit wingspan and placed at the bird's span by the object's uniform scale.

Proportions follow small to large birds (sparrow to gull): body length about 0.45 span, body
depth about 0.12 span, root chord about 0.22 span. The wingbeat frequency falls with size,
``f = 4.5 Hz * (span / 0.7 m) ** -0.8`` (times 0.85-1.15; a pigeon flaps at about 5 Hz, a gull at 3),
with a stroke half-amplitude of 35-55 degrees about a small dihedral. A gliding bird holds its wings
still at its dihedral; a flap-gliding one flaps a few beats, then glides.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .meshes import ObjectMesh, _Builder
from .templates import template
from .scene import SceneObject
from .trajectories import Trajectory

#: Near-infrared albedo of plumage: dark crows to white gulls.
FEATHER_REFLECTIVITY = (0.08, 0.55)

#: Wing geometry at unit span: semi-span of a wing from its shoulder, root and tip chord.
_SEMI_SPAN = 0.47
_ROOT_CHORD = 0.22
_TIP_CHORD = 0.09
#: Shoulder offset from the body axis (the body's half width), at unit span.
_SHOULDER_Y = 0.03


def wingbeat_hz(span_m: float) -> float:
    """Nominal wingbeat frequency (Hz) of a bird of wingspan ``span_m`` (m)."""
    return float(4.5 * (span_m / 0.7) ** -0.8)


@dataclass(frozen=True)
class WingBeat:
    """The pose of one wing in the body frame: a roll about the body's x axis at the shoulder.

    The wing's elevation is ``dihedral + amplitude * sin(2 pi f tau + phase)`` while flapping and
    ``dihedral`` while gliding. With ``flaps`` > 0 the bird flap-glides: each cycle is ``flaps``
    beats then ``glide_s`` seconds of gliding (``tau`` is the time within the cycle, so the
    elevation is continuous); ``flaps`` = 0 with ``glide_s`` = 0 flaps forever; ``amplitude`` 0
    glides forever. ``bank_rad`` (> 0: to the right) raises the left wing and lowers the right one,
    as a bird banking in a turn.

    Attributes
    ----------
    side : int
        +1 the left wing (extends along +y), -1 the right (along -y).
    shoulder : (3,) body units
    frequency_hz, amplitude_rad, phase_rad, dihedral_rad : float
    flaps : int
    glide_s : float
    """

    side: int
    shoulder: tuple[float, float, float]
    frequency_hz: float
    amplitude_rad: float
    phase_rad: float
    dihedral_rad: float
    flaps: int = 0
    glide_s: float = 0.0
    bank_rad: float = 0.0

    def elevation(self, t: np.ndarray) -> np.ndarray:
        """(N,) wing elevation (rad, up positive) at times t (s)."""
        t = np.asarray(t, float)
        if self.flaps > 0:
            beat_s = self.flaps / self.frequency_hz
            tau = np.mod(t, beat_s + self.glide_s)
            stroke = np.where(tau < beat_s, np.sin(2 * np.pi * self.frequency_hz * tau), 0.0)
        else:
            stroke = np.sin(2 * np.pi * self.frequency_hz * t + self.phase_rad)
        return self.dihedral_rad + self.amplitude_rad * stroke + self.side * self.bank_rad

    def local_pose(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        a = self.side * self.elevation(t)
        c, s = np.cos(a), np.sin(a)
        R = np.zeros((len(a), 3, 3))
        R[:, 0, 0] = 1.0
        R[:, 1, 1], R[:, 1, 2], R[:, 2, 1], R[:, 2, 2] = c, -s, s, c
        return R, self.local_offsets(t)

    def local_offsets(self, t: np.ndarray) -> np.ndarray:
        """(N, 3) the translations of :meth:`local_pose` alone: the shoulder, which does not move."""
        return np.broadcast_to(np.asarray(self.shoulder, float), (len(np.atleast_1d(t)), 3)).copy()


def _slab(outline: np.ndarray, thickness: float) -> tuple[np.ndarray, np.ndarray]:
    """A thin prism over a convex (x, y) outline (K, 2), centred on z = 0: vertices, faces."""
    k = len(outline)
    top = np.column_stack([outline, np.full(k, thickness / 2)])
    bottom = np.column_stack([outline, np.full(k, -thickness / 2)])
    fan = np.array([[0, i, i + 1] for i in range(1, k - 1)])
    sides = [[i, (i + 1) % k, k + i] for i in range(k)] + [[(i + 1) % k, k + (i + 1) % k, k + i]
                                                          for i in range(k)]
    faces = np.concatenate([fan, fan[:, ::-1] + k, np.array(sides)])
    return np.concatenate([top, bottom]), faces.astype(np.int32)


def _wing_outline(side: int, sweep: float) -> np.ndarray:
    """A tapered, swept wing from the shoulder (origin) outwards along ``side`` * y."""
    le_tip = -sweep * _SEMI_SPAN  # the leading edge sweeps back towards the tip
    pts = np.array([[0.35 * _ROOT_CHORD, 0.0], [le_tip + 0.02, _SEMI_SPAN],
                    [le_tip - _TIP_CHORD, _SEMI_SPAN * 0.97], [-0.65 * _ROOT_CHORD, 0.0]])
    pts[:, 1] *= side
    return pts if side > 0 else pts[::-1]  # counter-clockwise seen from above


@lru_cache(maxsize=256)
def bird_parts(seed: int, k: int) -> tuple[ObjectMesh, ObjectMesh, ObjectMesh]:
    """Body, left wing and right wing of pool bird ``k`` at unit span, in the body frame (each
    wing's origin at its shoulder, the wing level)."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, 2, k]))
    refl = float(rng.uniform(*FEATHER_REFLECTIVITY))
    length = 0.45 * rng.uniform(0.85, 1.15)
    depth = 0.12 * rng.uniform(0.8, 1.2)
    b = _Builder()
    sphere = template("sphere")
    b.part(sphere, (length * 0.38, depth / 2, depth / 2), translation=(0.0, 0, 0), reflectivity=refl)
    head = depth * 0.42
    b.part(sphere, (head * 1.2, head, head), translation=(length * 0.42, 0, depth * 0.15), reflectivity=refl)
    tail_len = length * 0.35
    tail = np.array([[-length * 0.3, -0.03], [-length * 0.3, 0.03], [-length * 0.3 - tail_len, 0.06],
                     [-length * 0.3 - tail_len, -0.06]])[::-1]
    b.add(*_slab(tail, 0.008), refl)
    body = b.build("bird", "bird")
    sweep = float(rng.uniform(0.05, 0.3))
    wings = []
    for side in (1, -1):
        w = _Builder()
        w.add(*_slab(_wing_outline(side, sweep), 0.012), refl * float(rng.uniform(0.9, 1.1)))
        wings.append(w.build("bird", "wing"))
    return body, wings[0], wings[1]


def bird(track_id: int, trajectory: Trajectory, span_m: float, rng: np.random.Generator,
         gliding: bool = False, pool_seed: int = 0, pool_size: int = 64,
         bank_rad: float = 0.0) -> list[SceneObject]:
    """The three scene objects of one bird of wingspan ``span_m`` (m) flying ``trajectory``.

    A flapping bird (``gliding`` False) beats its wings continuously or, one in two, flap-glides;
    a gliding one holds them at its dihedral, banked by ``bank_rad``.
    """
    body, left, right = bird_parts(pool_seed, int(rng.integers(pool_size)))
    f = wingbeat_hz(span_m) * float(rng.uniform(0.85, 1.15))
    amp = 0.0 if gliding else float(np.deg2rad(rng.uniform(35, 55)))
    dihedral = float(np.deg2rad(rng.uniform(2, 12)))
    phase = float(rng.uniform(0, 2 * np.pi))
    flaps, glide_s = (int(rng.integers(2, 6)), float(rng.uniform(0.3, 1.5))) if (
        not gliding and rng.random() < 0.5) else (0, 0.0)
    wings = tuple(
        SceneObject(track_id, mesh, trajectory, span_m, labelled=False,
                    joint=WingBeat(side, (0.0, side * _SHOULDER_Y, _shoulder_z(body)), f, amp, phase,
                                   dihedral, flaps, glide_s, bank_rad if gliding else 0.0))
        for side, mesh in ((1, left), (-1, right)))
    return [SceneObject(track_id, body, trajectory, span_m, parts=wings), *wings]


def _shoulder_z(body: ObjectMesh) -> float:
    """Height of the shoulders above the body axis, near the top of the torso."""
    return float(body.bounds[1, 2]) * 0.3
