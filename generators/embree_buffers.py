"""Fill an Embree triangle mesh's buffers from NumPy in one copy, through Embree's C API.

embreex's ``TriangleMesh`` copies every coordinate and index with a Python-level array lookup
(~1 µs a triangle); a `paper` worker's 128 pool trees (463 000 triangles) took ~0.45 s that way,
about a tenth of the whole run. Here the same geometry is made with Embree's own calls
(``rtcNewGeometry``, ``rtcSetNewGeometryBuffer``, ``rtcAttachGeometry``), called through ctypes
on the library embreex has loaded, and each buffer is filled by one NumPy assignment. The
vertices and triangles are the same float32 and uint32 values in the same order as embreex
would write, so the BVH and every hit (distance, face, barycentrics) are the same.

embreex exposes no pointer to its scene, so it is read from the ``EmbreeScene`` object: its first
C field (``rtcore_scene.pxd`` declares ``RTCScene scene_i`` before the public ``int
is_committed``). :func:`available` checks that layout once per process on a scratch scene (the
public field must sit right after the pointer, and Embree must name the scene's device as the one
embreex holds); where anything differs (another embreex, another platform) it says no, and the
caller uses embreex's own copy.
"""

from __future__ import annotations

import ctypes
import os
from functools import lru_cache

import numpy as np
from embreex import rtcore_scene

_TRIANGLE = 0  # RTC_GEOMETRY_TYPE_TRIANGLE
_INDEX, _VERTEX = 0, 1  # RTC_BUFFER_TYPE_*
_UINT3, _FLOAT3 = 0x5003, 0x9003  # RTC_FORMAT_*
_VERTEX_STRIDE = 16  # float3 padded to 16 bytes, as embreex allocates it (Embree reads 16 at a time)

_PTR = ctypes.sizeof(ctypes.c_void_p)
_HEAD = object.__basicsize__  # PyObject_HEAD: a cdef class's C fields start here

#: Off to make every mesh go through embreex's own copy (benchmarks, tests).
enabled = True


def _loaded_embree() -> str | None:
    """Path of the libembree4 this process has loaded (embreex's), or None."""
    try:
        with open("/proc/self/maps") as maps:
            for line in maps:
                path = line.split(maxsplit=5)[-1].strip()
                if os.path.basename(path).startswith("libembree4"):
                    return path
    except OSError:
        pass
    return None


def _field(obj: object, offset: int, ctype):
    return ctype.from_address(id(obj) + offset).value


@lru_cache(maxsize=1)
def _library():
    """The C library with the five calls declared, if embreex's object layout is the one expected."""
    path = _loaded_embree()
    if path is None or not hasattr(os, "RTLD_NOLOAD"):
        return None
    try:  # RTLD_NOLOAD: the very library embreex uses, never a second copy of it
        lib = ctypes.CDLL(path, mode=os.RTLD_NOLOAD | os.RTLD_LAZY)
    except OSError:
        return None
    vp = ctypes.c_void_p
    lib.rtcNewGeometry.argtypes, lib.rtcNewGeometry.restype = [vp, ctypes.c_int], vp
    lib.rtcSetNewGeometryBuffer.argtypes = [vp, ctypes.c_int, ctypes.c_uint, ctypes.c_int,
                                            ctypes.c_size_t, ctypes.c_size_t]
    lib.rtcSetNewGeometryBuffer.restype = vp
    lib.rtcCommitGeometry.argtypes = lib.rtcReleaseGeometry.argtypes = [vp]
    lib.rtcAttachGeometry.argtypes, lib.rtcAttachGeometry.restype = [vp, vp], ctypes.c_uint
    lib.rtcGetSceneDevice.argtypes, lib.rtcGetSceneDevice.restype = [vp], vp
    lib.rtcReleaseDevice.argtypes = [vp]
    return lib


def _layout_ok(lib, device) -> bool:
    """Whether ``EmbreeScene`` objects hold their ``RTCScene`` where this module reads it."""
    scene = rtcore_scene.EmbreeScene(device)
    if type(device).__basicsize__ != _HEAD + _PTR:  # EmbreeDevice: one pointer, no vtable
        return False
    for probe in (0x5EC7, 0x1A5E):  # the public int right after the scene pointer
        scene.is_committed = probe
        if _field(scene, _HEAD + _PTR, ctypes.c_int) != probe:
            return False
    scene.is_committed = 0
    handle = _field(scene, _HEAD, ctypes.c_void_p)
    if not handle:
        return False
    owner = lib.rtcGetSceneDevice(handle)  # Embree itself names the scene's device (and retains it)
    lib.rtcReleaseDevice(owner)
    return owner == _field(device, _HEAD, ctypes.c_void_p)


_CHECKED: list[bool] = []  # the layout check's answer (embreex's build decides it: once a process)


def available(device) -> bool:
    """Whether :func:`add_triangles` can be used with scenes of ``device`` in this process."""
    if not enabled:
        return False
    if not _CHECKED:
        lib = _library()
        _CHECKED.append(lib is not None and _layout_ok(lib, device))
    return _CHECKED[0]


def add_triangles(scene, vertices: np.ndarray, faces: np.ndarray) -> None:
    """Attach the triangles ``faces`` (int (F, 3)) over ``vertices`` (float (V, 3)) to ``scene``.

    Only where :func:`available` said yes. The vertices are written as float32 (NumPy's rounding,
    as ``astype``); the indices are checked against ``V`` first: Embree reads whatever a stray
    index points at.
    """
    nv, nt = len(vertices), len(faces)
    if nt == 0:
        raise ValueError("a mesh needs at least one triangle")
    if faces.min() < 0 or faces.max() >= nv:
        raise ValueError(f"mesh face indices must lie in [0, {nv}), got {faces.min()}..{faces.max()}")
    lib = _library()
    handle = _field(scene, _HEAD, ctypes.c_void_p)
    device = lib.rtcGetSceneDevice(handle)
    geom = lib.rtcNewGeometry(device, _TRIANGLE)
    lib.rtcReleaseDevice(device)
    if not geom:
        raise MemoryError("Embree could not make a triangle geometry")
    try:
        vp = lib.rtcSetNewGeometryBuffer(geom, _VERTEX, 0, _FLOAT3, _VERTEX_STRIDE, nv)
        ip = lib.rtcSetNewGeometryBuffer(geom, _INDEX, 0, _UINT3, 12, nt)
        if not vp or not ip:
            raise MemoryError(f"Embree could not allocate buffers for {nv} vertices, {nt} triangles")
        dst = np.ctypeslib.as_array((ctypes.c_float * (4 * nv)).from_address(vp)).reshape(nv, 4)
        dst[:, :3] = vertices
        dst[:, 3] = 0.0
        np.ctypeslib.as_array((ctypes.c_uint32 * (3 * nt)).from_address(ip)).reshape(nt, 3)[:] = faces
        lib.rtcCommitGeometry(geom)
        lib.rtcAttachGeometry(handle, geom)
    finally:
        lib.rtcReleaseGeometry(geom)  # the scene holds its own reference once attached
