"""Static and drifting clutter of drone size: balloons, pole tops, signs, lamp heads, loose branches.

Each mesh is built in its own frame at its real size (they are cheap, so none is pooled). A mounted
fixture (pole top, sign, lamp head) has its origin where it meets its pole's top, and the pole is a
separate object (:func:`pole`, origin at its foot), so that the fixture is labelled alone, as a
drone-sized thing at drone height. A balloon and a branch have their origin at their centre.
"""

from __future__ import annotations

import numpy as np

from .meshes import REFLECTIVITY, ObjectMesh, _Builder, _rot_x, _rot_z
from .templates import template

#: Albedo ranges at 905 nm of the clutter's materials.
CLUTTER_REFLECTIVITY: dict[str, tuple[float, float]] = {
    "pole": (0.15, 0.5),       # wood, concrete, galvanised steel
    "fixture": (0.2, 0.7),     # painted metal and plastic housings
    "sign": (0.5, 0.95),       # retro-reflective sheeting is bright
    "balloon": (0.3, 0.9),     # latex to foil
}

_ROT_Y90 = np.array([[0.0, 0, 1], [0, 1, 0], [-1, 0, 0]])  # +z onto +x


def _r(rng: np.random.Generator, material: str) -> float:
    lo_hi = CLUTTER_REFLECTIVITY.get(material) or REFLECTIVITY[material]
    return float(rng.uniform(*lo_hi))


def pole(rng: np.random.Generator, height_m: float) -> ObjectMesh:
    """A pole from the ground (z = 0) to ``height_m``, 0.05-0.15 m in radius."""
    b = _Builder()
    rad = float(rng.uniform(0.05, 0.15))
    b.part(template("cylinder", 12), (rad, rad, height_m), reflectivity=_r(rng, "pole"))
    return b.build("pole", "pole")


def pole_top(rng: np.random.Generator, size_m: float) -> ObjectMesh:
    """What sits on top of a utility or camera pole, ``size_m`` across: a crossarm with
    insulators, a camera housing on a bracket, or a radio box with antennas."""
    b = _Builder()
    r = _r(rng, "fixture")
    kind = rng.choice(["crossarm", "camera", "antenna"])
    if kind == "crossarm":
        b.part(template("box"), (0.09, size_m, 0.09), translation=(0, 0, 0.045), reflectivity=r)
        n = int(rng.integers(2, 4))
        for y in np.linspace(-0.42, 0.42, n) * size_m:
            b.part(template("cylinder", 8), (0.04, 0.04, 0.14), translation=(0, y, 0.09), reflectivity=r)
    elif kind == "camera":
        b.part(template("box"), (0.06, 0.06, 0.25), translation=(0, 0, 0.125), reflectivity=r)
        b.part(template("box"), (size_m, 0.35 * size_m, 0.3 * size_m), _rot_z(rng.uniform(-0.5, 0.5)),
               (0.25 * size_m, 0, 0.25 + 0.15 * size_m), reflectivity=r)
    else:
        box = np.array([0.25, 0.2, 0.4]) * size_m
        b.part(template("box"), box, translation=(0, 0, box[2] / 2), reflectivity=r)
        for y in (-0.4, 0.4):
            b.part(template("cylinder", 6), (0.02, 0.02, 0.6 * size_m), translation=(0, y * size_m, 0.0),
                   reflectivity=r)
    return b.build("pole_top", f"pole_top_{kind}")


def sign(rng: np.random.Generator, size_m: float) -> ObjectMesh:
    """A flat sign ``size_m`` across (rectangle, disc, triangle or octagon) facing +x, its centre
    level with the post's top, in front of the post."""
    b = _Builder()
    r = _r(rng, "sign")
    shape = rng.choice(["rectangle", "disc", "triangle", "octagon"])
    x = 0.17  # in front of the widest post
    if shape == "rectangle":
        h = size_m * float(rng.uniform(0.4, 1.0))
        b.part(template("box"), (0.03, size_m, h), translation=(x, 0, 0), reflectivity=r)
    else:
        sections = {"disc": 24, "triangle": 3, "octagon": 8}[str(shape)]
        rad = size_m / 2
        # a flat cylinder turned to face +x: its axis (z) onto x
        b.part(template("cylinder", sections), (rad, rad, 0.03), _ROT_Y90, (x - 0.015, 0, 0), reflectivity=r)
    b.part(template("box"), (0.04, 0.08, 0.3 * size_m), translation=(x / 2, 0, 0), reflectivity=r)
    return b.build("sign", f"sign_{shape}")


def lamp_head(rng: np.random.Generator, size_m: float) -> ObjectMesh:
    """A street-lamp head ``size_m`` long on its arm, reaching out along +x from the pole top."""
    b = _Builder()
    r = _r(rng, "fixture")
    arm = float(rng.uniform(0.3, 1.2))
    b.part(template("cylinder", 8), (0.035, 0.035, arm), _ROT_Y90, (0, 0, 0), reflectivity=r)
    head = np.array([size_m / 2, size_m * rng.uniform(0.15, 0.25), size_m * rng.uniform(0.06, 0.12)])
    tilt = float(rng.uniform(0.0, 0.2))
    rot = np.array([[np.cos(tilt), 0, np.sin(tilt)], [0, 1, 0], [-np.sin(tilt), 0, np.cos(tilt)]])
    b.part(template("sphere"), head, rot, (arm + head[0] * 0.8, 0, 0), reflectivity=r)
    return b.build("lamp_head", "lamp_head")


def balloon(rng: np.random.Generator, diameter_m: float) -> ObjectMesh:
    """A balloon: a slightly tall ellipsoid and its knot, centred at the origin."""
    b = _Builder()
    r = _r(rng, "balloon")
    rad = diameter_m / 2
    b.part(template("sphere"), (rad, rad, 1.15 * rad), reflectivity=r)
    k = 0.08 * diameter_m
    b.part(template("cone", 8), (k, k, 1.5 * k), _rot_x(np.pi), (0, 0, -1.1 * rad), reflectivity=r)
    return b.build("balloon", "balloon")


def branch(rng: np.random.Generator, length_m: float) -> ObjectMesh:
    """A loose branch ``length_m`` long: a tilted stick, two to four twigs and a few leaves."""
    b = _Builder()
    bark = _r(rng, "bark")
    rad = float(rng.uniform(0.015, 0.04)) * (0.5 + length_m / 2)
    yaw, pitch = float(rng.uniform(0, 2 * np.pi)), float(rng.uniform(-1.2, 1.2))
    axis_rot = _rot_z(yaw) @ np.array([[np.cos(pitch), 0, np.sin(pitch)], [0, 1, 0],
                                       [-np.sin(pitch), 0, np.cos(pitch)]]) @ _ROT_Y90
    axis = axis_rot @ [0, 0, 1.0]
    start = -axis * length_m / 2
    b.part(template("cylinder", 6), (rad, rad, length_m), axis_rot, start, reflectivity=bark)
    tips = [start + axis * length_m]
    for _ in range(int(rng.integers(2, 5))):
        at = start + axis * length_m * rng.uniform(0.3, 0.9)
        d = axis + rng.normal(0, 0.8, 3)
        d /= np.linalg.norm(d)
        twig = length_m * float(rng.uniform(0.2, 0.45))
        # rotation taking +z onto d
        z = np.array([0, 0, 1.0])
        v, c = np.cross(z, d), float(d @ z)
        vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
        rot = np.eye(3) + vx + vx @ vx / (1 + c) if c > -0.999 else _rot_x(np.pi)
        b.part(template("cylinder", 5), (0.5 * rad, 0.5 * rad, twig), rot, at, reflectivity=bark)
        tips.append(at + d * twig)
    leaf = REFLECTIVITY["leaf"]
    for tip in tips:  # a small cluster of leaves at each tip
        n = int(rng.integers(4, 12))
        pos = tip + rng.normal(0, 0.06 * (0.5 + length_m), (n, 3))
        e1 = rng.normal(size=(n, 3))
        e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
        e2 = np.cross(e1, rng.normal(size=(n, 3)))
        e2 /= np.linalg.norm(e2, axis=1, keepdims=True)
        s = 0.06 * rng.uniform(0.7, 1.3, (n, 1))
        tri = np.stack([pos + s * e1, pos + s * (-0.5 * e1 + 0.866 * e2), pos + s * (-0.5 * e1 - 0.866 * e2)], 1)
        b.add(tri.reshape(-1, 3), np.arange(3 * n, dtype=np.int32).reshape(-1, 3),
              float(rng.uniform(*leaf)))
    return b.build("branch", "branch")


MOUNTED = {"pole_top": pole_top, "sign": sign, "lamp_head": lamp_head}
