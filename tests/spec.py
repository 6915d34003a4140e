"""The SPEC's small formulas and gains, shared by the tests' independent NumPy loops."""

import numpy as np

BOOK_K = [[2.0, 0.0, 0.0], [0.0, 5.0, 5.0]]
# Reverse driving: v_r < 0, so k22 must change sign for the e2-e3 loop to stay stable (SPEC §4).
REVERSE_K = [[2.0, 0.0, 0.0], [0.0, -5.0, 5.0]]


def wrap(a: np.ndarray) -> np.ndarray:
    """SPEC §3: wrap to (-pi, pi] by atan2(sin, cos)."""
    return np.arctan2(np.sin(a), np.cos(a))


def sinc(z: np.ndarray) -> np.ndarray:
    """SPEC §7: sin z / z, and 1 - z^2/6 for |z| < 1e-4."""
    small = np.abs(z) < 1e-4
    safe = np.where(small, 1.0, z)
    return np.where(small, 1.0 - z * z / 6.0, np.sin(safe) / safe)
