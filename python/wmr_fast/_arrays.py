"""Array-likes to contiguous float64 arrays, once, with messages that name the argument."""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np
import numpy.typing as npt

F64 = npt.NDArray[np.float64]


#: Up to this many elements the finiteness check runs in Python: a NumPy reduction's fixed cost
#: (~1 us) is most of a one-step simulation's wrapper time.
_SMALL = 16


def _all_finite(a: F64) -> bool:
    if a.size <= _SMALL:
        return all(map(math.isfinite, a.ravel().tolist()))
    return bool(np.isfinite(a).all())


def as_f64(name: str, value: Any, *, finite: bool = True) -> F64:
    """``value`` as a C-contiguous float64 array; a TypeError for what is not real numbers."""
    if isinstance(value, (str, bytes)) or value is None:
        raise TypeError(f"{name}: expected an array of real numbers, got {type(value).__name__}")
    try:
        arr = np.asarray(value)
    except Exception as exc:  # ragged lists and the like
        raise TypeError(f"{name}: cannot be read as an array ({exc})") from None
    # Kinds f, i, u: floating, signed and unsigned integer (faster than issubdtype). Booleans
    # are not real numbers here: a bool array of gains or poses is a mistake.
    if arr.dtype.kind not in "fiu":
        raise TypeError(f"{name}: expected real numbers, got dtype {arr.dtype}")
    if arr.dtype == np.float64 and arr.flags.c_contiguous:
        out = arr
    else:
        # ascontiguousarray makes a 0-d input 1-d; keep the caller's shape.
        out = np.ascontiguousarray(arr, dtype=np.float64).reshape(arr.shape)
    if finite and out.size and not _all_finite(out):
        bad = np.argwhere(~np.isfinite(out))[0]
        where = tuple(int(i) for i in bad)
        raise ValueError(f"{name}: must be finite, got {out[tuple(bad)]} at index {where}")
    return out


#: Most threads one call may ask for: the core starts a pool of that many OS threads and keeps it.
MAX_THREADS = 1024


def check_threads(threads: object) -> int | None:
    if threads is None:
        return None
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)):
        raise TypeError(f"threads: expected an int or None, got {type(threads).__name__}")
    if not 1 <= threads <= MAX_THREADS:
        raise ValueError(f"threads: must be >= 1 and <= {MAX_THREADS}, got {threads}")
    return int(threads)


@functools.cache
def memory_limit() -> int:
    """Half the machine's physical memory: what one request may ask for."""
    try:
        import os

        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")) // 2
    except (ValueError, OSError, AttributeError):
        return 8 << 30
