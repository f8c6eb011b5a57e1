"""The CPU target of the compiled kernels: the one process-wide numba setting nanorotor makes.

Importing this module calls :func:`prefer_wide_vectors` once. Every module that defines numba
kernels (integrators.kernel, .flows, .rng, .noise_step, .samples, feedback.compiled and
feedback.rigid_detector) imports it first, so the call is made before nanorotor compiles
anything; modules without kernels (config, io, thermal, the physics) do not import numba at all.
"""

from __future__ import annotations

import os

__all__ = ["KEEP_DEFAULT_ENV", "prefer_wide_vectors", "WIDE_VECTORS"]

#: environment variable that keeps LLVM's default vector width when set to 1
KEEP_DEFAULT_ENV = "NANOROTOR_LLVM_DEFAULT_VECTORS"


def prefer_wide_vectors() -> bool:
    """Drop LLVM's "prefer-256-bit" tuning on AVX-512 CPUs, before numba compiles anything.

    LLVM tunes Intel AVX-512 CPUs to vectorise with 256-bit registers (wide registers can lower
    the clock of mixed code). The kernels here are long, branch-free loops over 32 lanes that are
    compute-bound, and 512-bit vectors ran them 1.16-1.4x faster with bitwise-identical results
    (docs/performance.md). Nothing changes when the CPU lacks AVX-512, when the user has set
    NUMBA_CPU_NAME or NUMBA_CPU_FEATURES, or when NANOROTOR_LLVM_DEFAULT_VECTORS=1. The setting
    is process-wide and only takes effect if numba has not compiled anything yet (numba's cache
    keys include the features, so cached kernels of either kind are not mixed up).
    Returns whether the tuning was changed.
    """
    if os.environ.get(KEEP_DEFAULT_ENV, "") == "1":
        return False
    if os.environ.get("NUMBA_CPU_NAME") or os.environ.get("NUMBA_CPU_FEATURES"):
        return False
    from numba.core import config
    from numba.core.codegen import get_host_cpu_features

    if config.CPU_NAME is not None or config.CPU_FEATURES is not None:
        return False
    features = get_host_cpu_features()
    if "+avx512f" not in features.split(","):
        return False
    config.CPU_FEATURES = features + ",-prefer-256-bit"
    return True


#: whether this process compiles with 512-bit vectors (the result of the one call)
WIDE_VECTORS: bool = prefer_wide_vectors()
