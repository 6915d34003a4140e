"""The engine's signature: a hash of the numbers that a few fixed, small problems give, so that
results of builds whose numbers differ are never mixed — a resumed sweep's checkpoint, or the
tiles of a Dask worker that runs another wheel.

The package's version does not track the numbers: a new noise stream or a different rounding in
the kernel changes a noisy rollout's bits under the same version. The signature changes exactly
when the bits of a scenario, a rollout (pose noise, slip, lag, delay, a mismatched plant; each
law) or a linear verdict do, and it is the same on every CPU path, thread count and machine, as
the numbers themselves are.
"""

from __future__ import annotations

import functools
import hashlib

import numpy as np

from . import _core

__all__ = ["engine_signature"]


@functools.cache
def engine_signature() -> str:
    """The hex digest (16 characters) of the fixed problems' numbers, computed once per process
    (a few milliseconds)."""
    reference = _core.Reference.circle(ts=0.05, duration=3.0, radius=0.5, period=6.0)
    poses = _core.initial_poses(reference, (0.2, 0.2, 0.5), 11, 8)
    plants = _core.plant_scenarios(
        delay_steps=(0, 2),
        wheel_base_scale=(0.95, 1.05),
        wheel_scale=(0.97, 1.03),
        seed=12,
        samples=8,
    )
    gains = np.array([[1.0, 0.0, 0.0, 0.0, 2.0, 1.5], [4.0, 0.0, 0.0, 0.0, 9.0, 3.0]])
    noisy = _core.grid_stats(
        reference,
        gains,
        poses,
        robot=_core.Robot.small(),
        threads=1,
        pose_std=(0.01, 0.01, 0.02),
        slip_std=0.05,
        lag_tau=0.05,
        seed=13,
        plant=plants,
    )
    # Every law the lanes compile (each kind of law is its own copy of the loop), plain.
    laws = [
        _core.grid_stats(reference, gains, poses, threads=1, law=law)
        for law in ("linear", "scheduled", "nonlinear", "ramsete", "ltv", "lqr")
    ]
    linear = _core.linear_map(reference, gains, threads=1, delay_steps=1)
    h = hashlib.sha256()
    for part in (noisy, *laws, linear):
        for name in sorted(part):
            h.update(name.encode())
            h.update(np.ascontiguousarray(part[name]).tobytes())
    for a in (poses, plants):
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:16]
