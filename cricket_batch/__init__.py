"""cricket-batch: when should a track-legged robot stop rolling and start walking?"""

import os as _os

from ._version import __version__

# OpenBLAS (numpy's BLAS: the gaits' small matrix products and norms) picks its kernels by
# CPU, and kernels for different CPUs round differently: the same walking trial gave 136.18
# J on an AMD EPYC (Haswell kernels) and 137.90 J on an earlier machine.  One kernel set
# on every x86-64 CPU that has it (AVX2 and FMA) keeps results the same from machine to
# machine.  Set before numpy loads (worker processes inherit it); a value already set wins.
BLAS_CORETYPE = "Haswell"


def _pin_blas_kernels() -> None:
    if "OPENBLAS_CORETYPE" in _os.environ:
        return
    try:
        with open("/proc/cpuinfo") as f:
            flags = next((ln for ln in f if ln.startswith("flags")), "").split()
    except OSError:  # not Linux: OpenBLAS chooses
        return
    if "avx2" in flags and "fma" in flags:
        _os.environ["OPENBLAS_CORETYPE"] = BLAS_CORETYPE


_pin_blas_kernels()


# The Python API (docs/API.md), loaded on first use so that `import cricket_batch` stays
# light and the pin above runs before numpy loads.
_API = ("config", "trial", "sweep", "rows", "series", "table", "lookup")
__all__ = ["BLAS_CORETYPE", "__version__", *_API]


def __getattr__(name: str):
    if name in _API:
        from . import api

        return getattr(api, name)
    raise AttributeError(f"module 'cricket_batch' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
