"""Which machine code computes the generator's floats here: the key of the bit-for-bit pins.

The same preset, version and seed cast the same rays onto the same scenes on every machine, but the
last bits of the floats depend on the code the libraries pick for the CPU at run time (measured on
the pinned presets, every other field equal): Embree's ISA moves hit distances by a float32 unit
or two (up to 4e-5 m with its SSE kernels), NumPy's AVX-512 loops move labels by ~1e-15, and
OpenBLAS's kernel (SkylakeX on Intel, Haswell on AMD Zen 4, both AVX-512 machines) moves the labels
of a tilted mount by ~1e-16. Pins of exact bytes are therefore kept per key; content is compared
within float rounding everywhere.
"""

from __future__ import annotations

import platform


def _embree_isa(features: dict) -> str:
    # the widest of embreex's compiled targets (SSE2, SSE4.2, AVX, AVX2, AVX-512) the CPU runs
    for isa, needs in (("avx512", ("AVX512_SKX",)), ("avx2", ("AVX2", "FMA3", "BMI2", "LZCNT")),
                       ("avx", ("AVX",)), ("sse4.2", ("SSE42",))):
        if all(features.get(f) for f in needs):
            return isa
    return "sse2"


def numeric_platform() -> str:
    """``machine/embree ISA/NumPy's dispatch targets/BLAS kernel``, e.g.
    ``x86_64/avx512/X86_V3+X86_V4+AVX512_ICL/Haswell``."""
    from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__
    from threadpoolctl import threadpool_info

    machine = platform.machine()
    isa = _embree_isa(__cpu_features__) if machine in ("x86_64", "AMD64") else machine
    simd = "+".join(t for t in __cpu_dispatch__ if __cpu_features__.get(t)) or "baseline"
    blas = ",".join(sorted({str(i.get("architecture")) for i in threadpool_info()
                            if i.get("user_api") == "blas"})) or "none"
    return f"{machine}/{isa}/{simd}/{blas}"
