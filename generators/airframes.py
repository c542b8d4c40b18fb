"""Drones that vary like real ones: multirotors of 4, 6 or 8 rotors, fixed wings and VTOL quadplanes,
with or without a payload or landing gear.

Every airframe is built at unit span in its own frame (+x forward, +z up, origin at the centre of
the body or the wing) and placed at its span by the object's uniform scale, so that span and
airframe are drawn independently and size does not name the class. Span is the overall width: tip
to tip of opposite propellers for a multirotor, wingtip to wingtip otherwise.
"""

from __future__ import annotations

import numpy as np

from skyscan.rotations import matrix_from_rotvec

from . import meshes
from .meshes import ObjectMesh, _Builder, _rot_x, _rot_z
from .templates import template

AIRFRAME_KINDS = ("quadcopter", "hexacopter", "octocopter", "fixed_wing", "vtol")

#: Albedo range of the airframes here: black carbon fibre to white consumer shells.
AIRFRAME_REFLECTIVITY = (0.05, 0.6)

_ROTORS = {"quadcopter": 4, "hexacopter": 6, "octocopter": 8}
_ROT_Y90 = np.array([[0.0, 0, 1], [0, 1, 0], [-1, 0, 0]])  # +z onto +x


def _add_mesh(b: _Builder, mesh: ObjectMesh) -> None:
    b.add(mesh.vertices, mesh.faces, mesh.reflectivity)


def _box(b: _Builder, size, centre, r: float, rotation=None) -> None:
    b.part(template("box"), size, rotation, centre, reflectivity=r)


def _rod_x(b: _Builder, radius: float, length: float, start_x: float, y: float, z: float, r: float) -> None:
    """A cylinder along +x from ``start_x``."""
    b.part(template("cylinder", 10), (radius, radius, length), _ROT_Y90, (start_x, y, z), reflectivity=r)


def _rotor(b: _Builder, rng: np.random.Generator, centre, prop_r: float, r: float) -> None:
    """A motor and a two-blade propeller above it, horizontal, at ``centre``."""
    cx, cy, cz = centre
    b.part(template("cylinder", 8), (0.25 * prop_r, 0.25 * prop_r, 0.06), translation=(cx, cy, cz), reflectivity=r)
    _box(b, (2 * prop_r, 0.12 * prop_r, 0.008), (cx, cy, cz + 0.065), r, _rot_z(rng.uniform(0, np.pi)))


def _landing_gear(b: _Builder, bottom_z: float, half_x: float, half_y: float, r: float) -> float:
    """Two skids on four struts below ``bottom_z``; returns the new bottom."""
    leg = 0.12
    for y in (-half_y, half_y):
        for x in (-0.6 * half_x, 0.6 * half_x):
            _box(b, (0.012, 0.012, leg), (x, y, bottom_z - leg / 2), r)
        _box(b, (2 * half_x, 0.015, 0.015), (0.0, y, bottom_z - leg), r)
    return bottom_z - leg - 0.008


def _payload(b: _Builder, rng: np.random.Generator, bottom_z: float, r: float) -> None:
    """A gimbal camera (a ball) or a parcel (a box) hung below ``bottom_z``."""
    if rng.random() < 0.5:
        rad = float(rng.uniform(0.04, 0.07))
        b.part(template("sphere"), (rad, rad, rad), translation=(0.05, 0, bottom_z - rad), reflectivity=r)
    else:
        size = rng.uniform(0.1, 0.25, 3) * [1.0, 1.0, 0.7]
        _box(b, size, (0.0, 0.0, bottom_z - 0.02 - size[2] / 2), float(rng.uniform(0.2, 0.8)))


def multirotor(rng: np.random.Generator, rotors: int, payload: bool, gear: bool) -> ObjectMesh:
    """A 4-, 6- or 8-rotor drone of unit span (see :func:`.meshes.drone`) with its extras."""
    base = meshes.drone(rng, 1.0, rotors, reflectivity=AIRFRAME_REFLECTIVITY)
    b = _Builder()
    _add_mesh(b, base)
    r = float(base.reflectivity[0])
    bottom = float(base.bounds[0, 2])
    if gear:
        bottom = _landing_gear(b, bottom, 0.14, 0.11, r)
    if payload:
        _payload(b, rng, bottom + (0.1 if gear else 0.0), r)
    return b.build("drone", base.kind)


def fixed_wing(rng: np.random.Generator, payload: bool, gear: bool, vtol: bool = False) -> ObjectMesh:
    """A fixed-wing drone of unit wingspan: fuselage, wing, tailplane, fin and propeller; with
    ``vtol`` a quadplane, with two booms carrying four lift rotors."""
    b = _Builder()
    r = float(rng.uniform(*AIRFRAME_REFLECTIVITY))
    length = float(rng.uniform(0.5, 0.8))
    fr = float(rng.uniform(0.03, 0.05))
    chord = float(rng.uniform(0.12, 0.2))
    _rod_x(b, fr, length, -0.65 * length, 0.0, 0.0, r)  # fuselage, nose at +0.35 length
    wing_z = fr * float(rng.choice([0.0, 0.9]))  # mid or high wing
    _box(b, (chord, 1.0, 0.015), (0.0, 0.0, wing_z), r)
    tail_x = -0.65 * length + 0.05
    _box(b, (0.6 * chord, 0.3, 0.01), (tail_x, 0.0, 0.0), r)
    fin_h = float(rng.uniform(0.08, 0.14))
    _box(b, (0.6 * chord, 0.01, fin_h), (tail_x, 0.0, fin_h / 2), r)
    pusher = rng.random() < 0.5
    prop_x = tail_x - 0.03 if pusher else 0.35 * length + 0.01
    _box(b, (0.01, 0.25, 0.02), (prop_x, 0.0, 0.0), r, _rot_x(rng.uniform(0, np.pi)))
    bottom = -fr
    if vtol:
        boom_y = float(rng.uniform(0.18, 0.3))
        boom_len = float(rng.uniform(0.5, 0.7))
        prop_r = 0.45 * boom_len / 2
        for y in (-boom_y, boom_y):
            _rod_x(b, 0.012, boom_len, -boom_len / 2, y, wing_z - 0.02, r)
            for x in (-boom_len / 2, boom_len / 2):
                _rotor(b, rng, (x, y, wing_z - 0.01), prop_r, r)
    if gear:
        for x, y in ((0.25 * length, 0.0), (-0.1, -0.12), (-0.1, 0.12)):
            _box(b, (0.01, 0.01, 0.1), (x, y, -fr - 0.05), r)
        bottom = -fr - 0.1
    if payload:
        _rod_x(b, 0.035, 0.2, -0.1, 0.0, bottom - 0.035, r)  # a pod under the fuselage
    return b.build("drone", "vtol" if vtol else "fixed_wing")


def airframe(rng: np.random.Generator, kind: str, payload: bool = False, gear: bool = False) -> ObjectMesh:
    """A unit-span drone of ``kind`` (one of :data:`AIRFRAME_KINDS`)."""
    if kind in _ROTORS:
        return multirotor(rng, _ROTORS[kind], payload, gear)
    if kind in ("fixed_wing", "vtol"):
        return fixed_wing(rng, payload, gear, vtol=kind == "vtol")
    raise ValueError(f"unknown airframe {kind!r}; known: {', '.join(AIRFRAME_KINDS)}")


def tilted(mesh: ObjectMesh, angle_rad: float, axis_azimuth_rad: float) -> ObjectMesh:
    """``mesh`` tilted by ``angle_rad`` about the horizontal axis at ``axis_azimuth_rad``."""
    if angle_rad == 0.0:
        return mesh
    R = matrix_from_rotvec(angle_rad * np.array([np.cos(axis_azimuth_rad), np.sin(axis_azimuth_rad), 0.0]))
    return ObjectMesh(mesh.vertices @ R.T, mesh.faces, mesh.reflectivity, mesh.class_id, mesh.kind)
