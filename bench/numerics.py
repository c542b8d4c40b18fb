"""Which machine code computed a dataset's or a run's floats here: the numeric platform a run records.

The same preset, version and seed cast the same rays onto the same scenes on every machine, but the
last bits of the floats depend on the code the libraries pick for the CPU at run time (measured on
the pinned presets, every other field equal): Embree's ISA moves hit distances by a float32 unit
or two (up to 4.2e-5 m with its SSE kernels), NumPy's AVX-512 loops move labels by ≤ 1.8e-15, and
OpenBLAS's kernel (SkylakeX on Intel, Haswell on AMD Zen 4, both AVX-512 machines) moves the labels
of a tilted mount by ≤ 4.4e-16. So bit-for-bit equality is to be expected only between machines of
one numeric platform: the tests keep their pins of exact bytes per platform, and a run records
its platform beside its host (``run.yaml``'s ``host.numeric_platform``).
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
    """``machine/Embree's ISA/NumPy's dispatch targets/BLAS kernel``, e.g.
    ``x86_64/avx512/X86_V3+X86_V4+AVX512_ICL/Haswell`` (Embree's is the widest target embreex
    was built for that the CPU runs; ``unknown`` parts where a library does not say)."""
    from threadpoolctl import threadpool_info

    try:
        from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__
    except ImportError:  # a NumPy without these (private) tables
        __cpu_dispatch__, __cpu_features__ = [], {}

    machine = platform.machine()
    isa = _embree_isa(__cpu_features__) if machine in ("x86_64", "AMD64") else machine
    simd = "+".join(t for t in __cpu_dispatch__ if __cpu_features__.get(t)) or "baseline"
    blas = ",".join(sorted({str(i.get("architecture") or "unknown") for i in threadpool_info()
                            if i.get("user_api") == "blas"})) or "none"
    return f"{machine}/{isa}/{simd}/{blas}"
