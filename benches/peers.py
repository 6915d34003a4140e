"""One closed loop (SPEC §7) in NumPy, numba and JAX beside ``wmr_fast.simulate``, in one process.

Workload: the figure-eight (Ts = 0.033 s, N steps), ``Robot.small()`` limits (saturation, each
wheel's speed limit included, and the wheel acceleration limit), the book's gains, B rollouts from
random initial errors; only ISE and the final error are kept. Each peer is skipped when it is not
installed. Prints robot-steps/s, ratios, the largest relative ISE difference against wmr_fast, and
then (issue 10) the disturbance cases: NumPy and numba with the noise model of ``wmr_fast.Noise``
(pose noise on the measured pose, a first-order wheel lag, per-wheel slip; their own normals)
checked against ``simulate`` within Monte-Carlo error, and a table of ``simulate`` plain / pose
noise / slip / lag / all three / ``record=True`` on 1 and 2 threads beside numba and NumPy plain
and with all three, at each ``--noise-batch`` B (and a first record, in fresh memory, apart from
the repeated ones, which reuse the memory of the record before); then the per-call overhead at
B = 1, the default map end to end (`wmr-fast sweep` in a fresh process) and the peak memory of a
B = 1,000,000 call (Linux).

    python benches/peers.py [--quick] [--batch 4096] [--steps 1000] [--repeat 5]
                            [--noise-batch 4096 65536]

``--quick``: B = 512 (noise table 256 and 1024), N = 200, one repeat, for a smoke check.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path

import numpy as np

import wmr_fast as w

TS = 0.033
GAINS = np.array([[2.0, 0.0, 0.0], [0.0, 5.0, 5.0]])


def setup(batch: int, steps: int) -> tuple[w.Reference, np.ndarray, w.Robot]:
    ref = w.Reference.figure_eight(ts=TS, duration=steps * TS)
    assert ref.steps == steps
    rng = np.random.default_rng(0)
    e = rng.uniform(-1, 1, (batch, 3)) * [0.3, 0.3, 0.5]
    x0, y0, th0 = ref.x[0], ref.y[0], ref.theta[0]
    th = th0 - e[:, 2]
    poses = np.stack(
        [
            x0 - (np.cos(th) * e[:, 0] - np.sin(th) * e[:, 1]),
            y0 - (np.sin(th) * e[:, 0] + np.cos(th) * e[:, 1]),
            np.arctan2(np.sin(th), np.cos(th)),
        ],
        axis=1,
    )
    return ref, poses, w.Robot.small()


def wrap(a: np.ndarray) -> np.ndarray:
    return np.arctan2(np.sin(a), np.cos(a))


def noise_params(noise: w.Noise | None) -> tuple[np.ndarray, float, float]:
    """``(pose_std (3,), slip_std, lag)`` of ``noise``, ``lag = 1 - exp(-Ts/tau)`` (0: none)."""
    if noise is None:
        return np.zeros(3), 0.0, 0.0
    lag = 1.0 - math.exp(-TS / noise.lag_tau) if noise.lag_tau > 0 else 0.0
    return np.array(noise.pose_std, dtype=float), noise.slip_std, lag


def numpy_loop(
    ref: w.Reference,
    poses: np.ndarray,
    robot: w.Robot,
    noise: w.Noise | None = None,
    rng: np.random.Generator | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """SPEC §6–§7 vectorised over the batch, one Python iteration per step; with ``noise``, the
    model of ``wmr_fast.Noise`` (normals from ``rng``): the controller sees the pose plus
    Gaussian noise, each wheel follows its (acceleration-limited) command through the first-order
    lag, and each wheel's speed is multiplied by ``1 + slip_std * n``."""
    xr, yr, thr, vr, wr = ref.x, ref.y, ref.theta, ref.v, ref.w
    wb, vmax, wmax, dv = robot.wheel_base, robot.v_max, robot.w_max, robot.a_max * TS
    wheel_max = robot.wheel_speed_max
    pstd, slip, lag = noise_params(noise)
    pose_on = bool(pstd.any())
    if rng is None:
        rng = np.random.default_rng(1)
    b = poses.shape[0]
    x, y, th = (poses[:, i].copy() for i in range(3))
    prev_r = np.zeros_like(x)
    prev_l = np.zeros_like(x)
    act_r = np.zeros_like(x)  # wheel speeds after the lag
    act_l = np.zeros_like(x)
    ise = np.zeros_like(x)
    for k in range(ref.steps):
        s, c = np.sin(th), np.cos(th)
        dx, dy = xr[k] - x, yr[k] - y
        e1, e2, e3 = c * dx + s * dy, -s * dx + c * dy, wrap(thr[k] - th)
        ise += TS * (e1 * e1 + e2 * e2 + e3 * e3)
        if pose_on:  # the controller's error, from the measured pose
            m = rng.standard_normal((3, b))
            xm, ym, thm = x + pstd[0] * m[0], y + pstd[1] * m[1], th + pstd[2] * m[2]
            s, c = np.sin(thm), np.cos(thm)
            dx, dy = xr[k] - xm, yr[k] - ym
            e1, e2, e3 = c * dx + s * dy, -s * dx + c * dy, wrap(thr[k] - thm)
        v = vr[k] * np.cos(e3) + GAINS[0, 0] * e1 + GAINS[0, 1] * e2 + GAINS[0, 2] * e3
        om = wr[k] + GAINS[1, 0] * e1 + GAINS[1, 1] * e2 + GAINS[1, 2] * e3
        sigma = np.maximum(np.maximum(1.0, np.abs(v) / vmax), np.abs(om) / wmax)
        sigma = np.maximum(sigma, (np.abs(v) + 0.5 * np.abs(om) * wb) / wheel_max)
        v, om = v / sigma, om / sigma
        right, left = v + 0.5 * om * wb, v - 0.5 * om * wb
        right = np.where(
            np.abs(right - prev_r) > dv, prev_r + np.copysign(dv, right - prev_r), right
        )
        left = np.where(np.abs(left - prev_l) > dv, prev_l + np.copysign(dv, left - prev_l), left)
        prev_r, prev_l = right, left
        if lag > 0:
            act_r = act_r + lag * (right - act_r)
            act_l = act_l + lag * (left - act_l)
            right, left = act_r, act_l
        if slip > 0:
            m = rng.standard_normal((2, b))
            right, left = right * (1.0 + slip * m[0]), left * (1.0 + slip * m[1])
        v, om = 0.5 * (right + left), (right - left) / wb
        half = 0.5 * om * TS
        with np.errstate(invalid="ignore"):  # 0/0 where the series is taken instead
            sinc = np.where(np.abs(half) < 1e-4, 1.0 - half * half / 6.0, np.sin(half) / half)
        arc = v * TS * sinc
        x, y = x + arc * np.cos(th + half), y + arc * np.sin(th + half)
        th = wrap(th + om * TS)
    n = ref.steps
    s, c = np.sin(th), np.cos(th)
    dx, dy = xr[n] - x, yr[n] - y
    final = np.stack([c * dx + s * dy, -s * dx + c * dy, wrap(thr[n] - th)], axis=1)
    return ise, final


def numba_loop() -> Callable[..., tuple[np.ndarray, np.ndarray]] | None:
    if importlib.util.find_spec("numba") is None:
        return None
    import numba

    @numba.njit(parallel=True, fastmath=False, cache=False)
    def run(xr, yr, thr, vr, wr, poses, k, wb, vmax, wmax, wheel_max, dv, ts):  # type: ignore[no-untyped-def]  # noqa: E501
        b = poses.shape[0]
        n = xr.shape[0] - 1
        ise = np.zeros(b)
        final = np.zeros((b, 3))
        for i in numba.prange(b):
            x, y, th = poses[i, 0], poses[i, 1], poses[i, 2]
            prev_r = 0.0
            prev_l = 0.0
            acc = 0.0
            for j in range(n + 1):
                s, c = math.sin(th), math.cos(th)
                dx, dy = xr[j] - x, yr[j] - y
                e1 = c * dx + s * dy
                e2 = -s * dx + c * dy
                a = thr[j] - th
                e3 = math.atan2(math.sin(a), math.cos(a))
                if j == n:
                    final[i, 0], final[i, 1], final[i, 2] = e1, e2, e3
                    break
                acc += ts * (e1 * e1 + e2 * e2 + e3 * e3)
                v = vr[j] * math.cos(e3) + k[0, 0] * e1 + k[0, 1] * e2 + k[0, 2] * e3
                om = wr[j] + k[1, 0] * e1 + k[1, 1] * e2 + k[1, 2] * e3
                sigma = max(max(1.0, abs(v) / vmax), abs(om) / wmax)
                sigma = max(sigma, (abs(v) + 0.5 * abs(om) * wb) / wheel_max)
                v, om = v / sigma, om / sigma
                right, left = v + 0.5 * om * wb, v - 0.5 * om * wb
                if abs(right - prev_r) > dv:
                    right = prev_r + math.copysign(dv, right - prev_r)
                if abs(left - prev_l) > dv:
                    left = prev_l + math.copysign(dv, left - prev_l)
                prev_r, prev_l = right, left
                v, om = 0.5 * (right + left), (right - left) / wb
                half = 0.5 * om * ts
                sinc = 1.0 - half * half / 6.0 if abs(half) < 1e-4 else math.sin(half) / half
                arc = v * ts * sinc
                x += arc * math.cos(th + half)
                y += arc * math.sin(th + half)
                a = th + om * ts
                th = math.atan2(math.sin(a), math.cos(a))
            ise[i] = acc
        return ise, final

    def call(ref: w.Reference, poses: np.ndarray, robot: w.Robot) -> tuple[np.ndarray, np.ndarray]:
        return run(  # type: ignore[no-any-return]
            ref.x, ref.y, ref.theta, ref.v, ref.w, poses, GAINS, robot.wheel_base, robot.v_max,
            robot.w_max, robot.wheel_speed_max, robot.a_max * TS, TS,
        )  # fmt: skip

    return call


def numba_noisy_loop() -> Callable[..., tuple[np.ndarray, np.ndarray]] | None:
    """The loop of :func:`numba_loop` with the noise model of :func:`numpy_loop`, normals from
    numba's ``np.random`` inside ``prange`` (the legacy API: numba keeps one generator state per
    thread for it, which it does not for a ``Generator``)."""
    if importlib.util.find_spec("numba") is None:
        return None
    import numba

    @numba.njit(parallel=True, fastmath=False, cache=False)
    def run(xr, yr, thr, vr, wr, poses, k, wb, vmax, wmax, wheel_max, dv, ts, pstd, slip, lag):  # type: ignore[no-untyped-def]  # noqa: E501
        b = poses.shape[0]
        n = xr.shape[0] - 1
        ise = np.zeros(b)
        final = np.zeros((b, 3))
        pose_on = pstd[0] > 0.0 or pstd[1] > 0.0 or pstd[2] > 0.0
        for i in numba.prange(b):
            x, y, th = poses[i, 0], poses[i, 1], poses[i, 2]
            prev_r = 0.0
            prev_l = 0.0
            act_r = 0.0
            act_l = 0.0
            acc = 0.0
            for j in range(n + 1):
                s, c = math.sin(th), math.cos(th)
                dx, dy = xr[j] - x, yr[j] - y
                e1 = c * dx + s * dy
                e2 = -s * dx + c * dy
                a = thr[j] - th
                e3 = math.atan2(math.sin(a), math.cos(a))
                if j == n:
                    final[i, 0], final[i, 1], final[i, 2] = e1, e2, e3
                    break
                acc += ts * (e1 * e1 + e2 * e2 + e3 * e3)
                if pose_on:
                    xm = x + pstd[0] * np.random.standard_normal()  # noqa: NPY002
                    ym = y + pstd[1] * np.random.standard_normal()  # noqa: NPY002
                    thm = th + pstd[2] * np.random.standard_normal()  # noqa: NPY002
                    s, c = math.sin(thm), math.cos(thm)
                    dx, dy = xr[j] - xm, yr[j] - ym
                    e1 = c * dx + s * dy
                    e2 = -s * dx + c * dy
                    a = thr[j] - thm
                    e3 = math.atan2(math.sin(a), math.cos(a))
                v = vr[j] * math.cos(e3) + k[0, 0] * e1 + k[0, 1] * e2 + k[0, 2] * e3
                om = wr[j] + k[1, 0] * e1 + k[1, 1] * e2 + k[1, 2] * e3
                sigma = max(max(1.0, abs(v) / vmax), abs(om) / wmax)
                sigma = max(sigma, (abs(v) + 0.5 * abs(om) * wb) / wheel_max)
                v, om = v / sigma, om / sigma
                right, left = v + 0.5 * om * wb, v - 0.5 * om * wb
                if abs(right - prev_r) > dv:
                    right = prev_r + math.copysign(dv, right - prev_r)
                if abs(left - prev_l) > dv:
                    left = prev_l + math.copysign(dv, left - prev_l)
                prev_r, prev_l = right, left
                if lag > 0.0:
                    act_r += lag * (right - act_r)
                    act_l += lag * (left - act_l)
                    right, left = act_r, act_l
                if slip > 0.0:
                    right *= 1.0 + slip * np.random.standard_normal()  # noqa: NPY002
                    left *= 1.0 + slip * np.random.standard_normal()  # noqa: NPY002
                v, om = 0.5 * (right + left), (right - left) / wb
                half = 0.5 * om * ts
                sinc = 1.0 - half * half / 6.0 if abs(half) < 1e-4 else math.sin(half) / half
                arc = v * ts * sinc
                x += arc * math.cos(th + half)
                y += arc * math.sin(th + half)
                a = th + om * ts
                th = math.atan2(math.sin(a), math.cos(a))
            ise[i] = acc
        return ise, final

    def call(
        ref: w.Reference, poses: np.ndarray, robot: w.Robot, noise: w.Noise | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        pstd, slip, lag = noise_params(noise)
        return run(  # type: ignore[no-any-return]
            ref.x, ref.y, ref.theta, ref.v, ref.w, poses, GAINS, robot.wheel_base, robot.v_max,
            robot.w_max, robot.wheel_speed_max, robot.a_max * TS, TS, pstd, slip, lag,
        )  # fmt: skip

    return call


def jax_loop() -> Callable[..., tuple[np.ndarray, np.ndarray]] | None:
    if importlib.util.find_spec("jax") is None:
        return None
    import jax

    jax.config.update("jax_enable_x64", True)
    import jax.numpy as jnp

    def jwrap(a):  # type: ignore[no-untyped-def]
        return jnp.arctan2(jnp.sin(a), jnp.cos(a))

    def error(x, y, th, xr, yr, thr):  # type: ignore[no-untyped-def]
        s, c = jnp.sin(th), jnp.cos(th)
        dx, dy = xr - x, yr - y
        return c * dx + s * dy, -s * dx + c * dy, jwrap(thr - th)

    @jax.jit
    def run(xr, yr, thr, vr, wr, poses, k, wb, vmax, wmax, wheel_max, dv):  # type: ignore[no-untyped-def]  # noqa: E501
        def step(state, r):  # type: ignore[no-untyped-def]
            x, y, th, prev_r, prev_l, ise = state
            e1, e2, e3 = error(x, y, th, r[0], r[1], r[2])
            ise = ise + TS * (e1 * e1 + e2 * e2 + e3 * e3)
            v = r[3] * jnp.cos(e3) + k[0, 0] * e1 + k[0, 1] * e2 + k[0, 2] * e3
            om = r[4] + k[1, 0] * e1 + k[1, 1] * e2 + k[1, 2] * e3
            sigma = jnp.maximum(jnp.maximum(1.0, jnp.abs(v) / vmax), jnp.abs(om) / wmax)
            sigma = jnp.maximum(sigma, (jnp.abs(v) + 0.5 * jnp.abs(om) * wb) / wheel_max)
            v, om = v / sigma, om / sigma
            right, left = v + 0.5 * om * wb, v - 0.5 * om * wb
            dr, dl = right - prev_r, left - prev_l
            right = jnp.where(jnp.abs(dr) > dv, prev_r + jnp.copysign(dv, dr), right)
            left = jnp.where(jnp.abs(dl) > dv, prev_l + jnp.copysign(dv, dl), left)
            v, om = 0.5 * (right + left), (right - left) / wb
            half = 0.5 * om * TS
            safe = jnp.where(jnp.abs(half) < 1e-4, 1.0, half)
            sinc = jnp.where(jnp.abs(half) < 1e-4, 1.0 - half * half / 6.0, jnp.sin(safe) / safe)
            arc = v * TS * sinc
            x, y = x + arc * jnp.cos(th + half), y + arc * jnp.sin(th + half)
            return (x, y, jwrap(th + om * TS), right, left, ise), None

        zeros = jnp.zeros(poses.shape[0])
        init = (poses[:, 0], poses[:, 1], poses[:, 2], zeros, zeros, zeros)
        refs = jnp.stack([xr[:-1], yr[:-1], thr[:-1], vr[:-1], wr[:-1]], axis=1)
        (x, y, th, _, _, ise), _ = jax.lax.scan(step, init, refs)
        return ise, jnp.stack(error(x, y, th, xr[-1], yr[-1], thr[-1]), axis=1)

    def call(ref: w.Reference, poses: np.ndarray, robot: w.Robot) -> tuple[np.ndarray, np.ndarray]:
        ise, final = run(
            ref.x, ref.y, ref.theta, ref.v, ref.w, poses, GAINS, robot.wheel_base, robot.v_max,
            robot.w_max, robot.wheel_speed_max, robot.a_max * TS,
        )  # fmt: skip
        return np.asarray(ise), np.asarray(final)

    return call


def wmr(threads: int) -> Callable[..., tuple[np.ndarray, np.ndarray]]:
    def call(ref: w.Reference, poses: np.ndarray, robot: w.Robot) -> tuple[np.ndarray, np.ndarray]:
        r = w.simulate(ref, GAINS, poses, robot=robot, threads=threads)
        return r.ise, r.final_error

    return call


# The disturbance cases of benches/common/mod.rs `cases()` (`record`: plain, with the record).
NOISE = {
    "pose noise": w.Noise(pose_std=(0.01, 0.01, 0.01)),
    "slip": w.Noise(slip_std=0.05),
    "lag": w.Noise(lag_tau=0.05),
    "all three": w.Noise(pose_std=(0.01, 0.01, 0.01), slip_std=0.05, lag_tau=0.05),
}
CASES = ("plain", "pose noise", "slip", "lag", "all three", "record")


def wmr_case(case: str, threads: int) -> Callable[..., object]:
    """``simulate`` for one of :data:`CASES`."""
    noise, record = NOISE.get(case), case == "record"

    def call(ref: w.Reference, poses: np.ndarray, robot: w.Robot) -> object:
        return w.simulate(
            ref, GAINS, poses, robot=robot, threads=threads, noise=noise, record=record
        )

    return call


def check_noise_models(
    peers: dict[str, Callable[..., tuple[np.ndarray, np.ndarray]]], batch: int, steps: int
) -> None:
    """Each peer's noisy ISE against ``simulate``'s on the same B initial poses, per noise case.

    Per rollout b, the disturbance moves the ISE by ``delta_b = ISE_b - plain ISE_b``. The peers
    draw other normals, so their ``delta_b`` differ from simulate's, but for the same model both
    are draws of one distribution: paired by rollout, ``mean(delta_peer - delta)`` (the mean ISE)
    and ``mean(|delta_peer| - |delta|)`` (the size of the disturbance's effect) are 0 within a
    few standard errors. ``simulate`` with seed 1 is checked the same way, as a control. The lag
    alone is deterministic: the same ISE up to rounding. For scale, the z a loop without the
    disturbance would get on the second test is printed too.
    """
    ref, poses, robot = setup(batch, steps)
    plain = w.simulate(ref, GAINS, poses, robot=robot).ise
    root_b = math.sqrt(batch)

    def z(d: np.ndarray) -> float:
        return float(d.mean() / (d.std() / root_b))

    print(f"noise models against wmr_fast.simulate (B={batch}, N={steps}, paired by rollout):")
    for case, noise in NOISE.items():
        want = w.simulate(ref, GAINS, poses, robot=robot, noise=noise, seed=0).ise
        delta = want - plain
        runs: dict[str, Callable[..., tuple[np.ndarray, np.ndarray]]] = {
            "wmr_fast seed=1": lambda r, p, rb, nz: (
                w.simulate(r, GAINS, p, robot=rb, noise=nz, seed=1).ise,
                None,
            ),
            **peers,
        }
        for name, f in runs.items():
            got = f(ref, poses, robot, noise)[0]
            assert np.isfinite(got).all(), (name, case)
            if case == "lag":  # no random numbers: the same rollouts
                rel = float(np.max(np.abs(got - want) / np.abs(want)))
                print(f"  {case:<10} {name:<15} max rel ISE diff {rel:.1e}")
                assert rel < 1e-9, (name, case, rel)
                continue
            d = got - plain
            z_mean, z_abs = z(d - delta), z(np.abs(d) - np.abs(delta))
            print(
                f"  {case:<10} {name:<15} mean ISE {got.mean():.6f} vs {want.mean():.6f}"
                f" ({z_mean:+.1f} SE); mean |ISE - plain| {np.abs(d).mean():.2e} vs"
                f" {np.abs(delta).mean():.2e} ({z_abs:+.1f} SE; without the disturbance:"
                f" {z(-np.abs(delta)):+.0f} SE)"
            )
            assert abs(z_mean) < 4.0 and abs(z_abs) < 4.0, (name, case, z_mean, z_abs)


def time_rounds(
    fs: dict[str, Callable[[], object]], repeat: int, pause_after: frozenset[str] = frozenset()
) -> dict[str, float]:
    """Best time of each of ``fs``, called in turn ``repeat`` rounds (so that a disturbed
    moment of the shared machine falls on all of them rather than on one); a second's pause
    after each call of the names in ``pause_after``, so that their worker threads park before
    the next call (see :func:`best_time`)."""
    for f in fs.values():
        f()  # warm-up
    time.sleep(1.0)
    best = dict.fromkeys(fs, math.inf)
    for _ in range(repeat):
        for name, f in fs.items():
            t = time.perf_counter()
            out = f()
            best[name] = min(best[name], time.perf_counter() - t)
            del out  # freeing a record (2.6 GB at B = 65536) is not part of the call
            if name in pause_after:
                time.sleep(1.0)
    return best


def noise_rates(
    b: int,
    steps: int,
    repeat: int,
    numba_noisy: Callable[..., tuple[np.ndarray, np.ndarray]] | None,
    numba_plain: Callable[..., tuple[np.ndarray, np.ndarray]] | None,
) -> tuple[dict[tuple[str, int], float], dict[str, float]]:
    """M robot-steps/s at B = ``b``: simulate per (case, threads), and the peers by name."""
    ref, poses, robot = setup(b, steps)
    m = b * steps / 1e6
    all3 = NOISE["all three"]
    rate: dict[tuple[str, int], float] = {}
    # numba `parallel=True` is timed in the same rounds as simulate on 2 threads: on a shared
    # VM whose speed moves by a third from minute to minute, peers timed minutes later gave
    # ratios that moved with it (14x and 9x at the two batch sizes of one run).
    numba_fs: dict[str, Callable[[], object]] = {}
    if numba_plain is not None and numba_noisy is not None:
        numba_fs["numba parallel, plain"] = partial(numba_plain, ref, poses, robot)
        numba_fs["numba parallel, all three"] = partial(numba_noisy, ref, poses, robot, all3)
    peer: dict[str, float] = {}
    for th in (1, 2):
        fs: dict[str, Callable[[], object]] = {
            case: partial(wmr_case(case, th), ref, poses, robot) for case in CASES
        }
        # The first record of a session writes into fresh memory (every page faults); the
        # rounds' records reuse the memory of the one before (rust/src/pool.rs).
        w.release_record_memory()
        t = time.perf_counter()
        out = fs["record"]()
        rate["record, first call", th] = m / (time.perf_counter() - t)
        del out
        if th == 2:
            fs |= numba_fs
        for case, t in time_rounds(fs, repeat, frozenset(numba_fs)).items():
            if case in numba_fs:
                peer[case] = m / t
            else:
                rate[case, th] = m / t
    numpy_fs: dict[str, Callable[[], object]] = {
        "NumPy, plain": partial(numpy_loop, ref, poses, robot),
        "NumPy, all three": partial(numpy_loop, ref, poses, robot, all3),
    }
    for name, f in numpy_fs.items():  # one at a time, each after a pause (see best_time)
        peer[name] = m / best_time(f, max(1, repeat // 2))
    return rate, peer


def noise_table(
    batches: list[int],
    steps: int,
    repeat: int,
    numba_noisy: Callable[..., tuple[np.ndarray, np.ndarray]] | None,
    numba_plain: Callable[..., tuple[np.ndarray, np.ndarray]] | None,
) -> None:
    """M robot-steps/s of simulate per case on 1 and 2 threads, and of numba ``parallel=True``
    and NumPy plain and with all three disturbances, at each B; and the issue's ratios."""
    for b in batches:
        rate, peer = noise_rates(b, steps, repeat, numba_noisy, numba_plain)
        p1, p2 = rate["plain", 1], rate["plain", 2]
        print(
            f"\nB={b} N={steps}: M robot-steps/s (simulate: best of {repeat} rounds of all"
            " cases, numba in the 2-thread rounds; NumPy after, one at a time)"
        )
        print("| case | threads=1 | threads=2 | % of plain, 1 thread | % of plain, 2 threads |")
        print("|---|---:|---:|---:|---:|")
        for case in (*CASES, "record, first call"):
            r1, r2 = rate[case, 1], rate[case, 2]
            print(f"| wmr_fast {case} | {r1:.1f} | {r2:.1f} | {r1 / p1:.0%} | {r2 / p2:.0%} |")
        for name, r in peer.items():
            print(f"| {name} | | {r:.1f} | | |")
        noisy1, noisy2 = rate["all three", 1], rate["all three", 2]
        for name, r in peer.items():
            if name.endswith("all three"):
                print(
                    f"wmr_fast all three / {name}: {noisy2 / r:.1f}x (2 threads),"
                    f" {noisy1 / r:.1f}x (1 thread)"
                )
        print(
            f"all three as % of plain: {noisy1 / p1:.0%} (1 thread), {noisy2 / p2:.0%} (2"
            f" threads); record as % of plain: {rate['record', 1] / p1:.0%} (1 thread),"
            f" {rate['record', 2] / p2:.0%} (2 threads); a first record (fresh memory):"
            f" {rate['record, first call', 1] / p1:.0%}, {rate['record, first call', 2] / p2:.0%}"
        )


def best_time(f: Callable[[], object], repeat: int) -> float:
    f()  # warm-up: compilation, caches, thread pools
    # Let the worker threads of whatever ran before (OpenMP, XLA) stop spinning and park: their
    # spinning would take the second core from a two-thread run.
    time.sleep(1.0)
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return min(times)


def overhead(rate: float, repeat: int) -> tuple[float, float, float]:
    """Best time of a B = 1 call of the default figure-eight (909 steps), that minus 909 steps at
    the batch throughput `rate`, and the best time of a 1-step call (nearly all overhead)."""
    ref = w.Reference.figure_eight()
    one = w.Reference.figure_eight(duration=TS)
    pose = np.array([1.1, 0.8, 0.0])
    calls = 2000

    def loop(r: w.Reference) -> Callable[[], None]:
        def f() -> None:
            for _ in range(calls):
                w.simulate(r, GAINS, pose, robot=w.Robot.small(), threads=1)

        return f

    t909 = best_time(loop(ref), repeat) / calls
    t1 = best_time(loop(one), repeat) / calls
    return t909, t909 - ref.steps / rate, t1


MEMORY_CHILD = """
import numpy as np, wmr_fast as w

def peak():
    # VmHWM, not ru_maxrss: Linux carries ru_maxrss over from the forking parent across exec.
    with open("/proc/self/status") as f:
        return next(int(x.split()[1]) for x in f if x.startswith("VmHWM"))

ref = w.Reference.figure_eight(duration=3.3)
p = np.tile([1.1, 0.8, 0.0], ({b}, 1))
before = peak()
r = w.simulate(ref, [[2, 0, 0], [0, 5, 5]], p, robot=w.Robot.small())
print(before, peak(), len(r))
"""


def memory(b: int) -> tuple[float, float]:
    """Peak resident memory [MB] of a fresh process before and after a B = `b` call (N = 100),
    the poses already made."""
    out = subprocess.run(
        [sys.executable, "-c", MEMORY_CHILD.format(b=b)], capture_output=True, text=True, check=True
    ).stdout.split()
    return int(out[0]) / 1024, int(out[1]) / 1024


def default_map(repeat: int) -> dict[str, float]:
    """The issue's map target, end to end: ``wmr-fast sweep`` with its defaults (48×48 gains ×
    128 scenarios × 909 steps, picture and NetCDF included) in a fresh process and a fresh folder;
    the best wall time of the repeats, less Python's bare start-up, and that run's breakdown from
    its ``summary.json``."""

    def wall(args: list[str]) -> float:
        t = time.perf_counter()
        subprocess.run([sys.executable, *args], check=True, capture_output=True)
        return time.perf_counter() - t

    startup = min(wall(["-c", "pass"]) for _ in range(5))
    best: dict[str, float] = {"wall_s": float("inf")}
    for _ in range(repeat):
        with tempfile.TemporaryDirectory() as out:
            t = wall(["-m", "wmr_fast", "sweep", "--out", out, "--no-progress"])
            if t < best["wall_s"]:
                timings = json.loads((Path(out) / "summary.json").read_text())["timings"]
                best = {"wall_s": t, "startup_s": startup, **timings}
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batch", type=int, default=4096)
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument(
        "--noise-batch", type=int, nargs="+", default=[4096, 65536],
        help="batch sizes of the noise table (issue 10)",
    )  # fmt: skip
    ap.add_argument(
        "--quick", action="store_true",
        help="a smoke check in under a minute: small B and N, one repeat",
    )  # fmt: skip
    args = ap.parse_args()
    if args.quick:
        args.batch, args.steps, args.repeat, args.noise_batch = 512, 200, 1, [256, 1024]
    ref, poses, robot = setup(args.batch, args.steps)
    steps = args.batch * args.steps
    numba_plain, numba_noisy = numba_loop(), numba_noisy_loop()

    peers: list[tuple[str, Callable[..., tuple[np.ndarray, np.ndarray]] | None, int]] = [
        ("numpy", numpy_loop, max(1, args.repeat // 2)),
        ("numba parallel", numba_plain, args.repeat),
        ("jax cpu", jax_loop(), args.repeat),
        # Cheap enough to repeat more: more chances of a moment when no one else holds a core.
        ("wmr_fast threads=1", wmr(1), 4 * args.repeat),
        ("wmr_fast threads=2", wmr(2), 4 * args.repeat),
    ]
    want, _ = wmr(1)(ref, poses, robot)
    rates: dict[str, float] = {}
    print(f"B={args.batch} N={args.steps} cpus={os.cpu_count()} (best wall time of the repeats)")
    print(f"{'implementation':<20} {'time [s]':>10} {'M steps/s':>10} {'max rel ISE diff':>17}")
    for name, f, repeat in peers:
        if f is None:
            print(f"{name:<20} {'not installed':>10}")
            continue
        ise, final = f(ref, poses, robot)
        assert np.isfinite(final).all()
        diff = float(np.max(np.abs(ise - want) / np.abs(want)))
        t = best_time(lambda f=f: f(ref, poses, robot), repeat)
        rates[name] = steps / t
        print(f"{name:<20} {t:>10.4f} {steps / t / 1e6:>10.1f} {diff:>17.2e}")
    fast = rates["wmr_fast threads=2"]
    print()
    for name, r in rates.items():
        if not name.startswith("wmr_fast"):
            print(f"wmr_fast threads=2 / {name:<15} {fast / r:6.1f}x")
    print(f"thread scaling 1 -> 2: {fast / rates['wmr_fast threads=1']:.2f}x")

    # Issue 10: the disturbance cases, the peers with the same noise model.
    print()
    noisy_peers: dict[str, Callable[..., tuple[np.ndarray, np.ndarray]]] = {"numpy": numpy_loop}
    if numba_noisy is not None:
        noisy_peers["numba parallel"] = numba_noisy
    check_noise_models(noisy_peers, args.batch, args.steps)
    noise_table(args.noise_batch, args.steps, args.repeat, numba_noisy, numba_plain)
    print()

    t909, beyond, t1 = overhead(rates["wmr_fast threads=1"], args.repeat)
    print(
        f"B=1, N=909: {t909 * 1e6:.1f} us per call, {beyond * 1e6:.1f} us beyond 909 steps at the"
        f" batch rate; N=1 call: {t1 * 1e6:.1f} us"
    )
    m = default_map(max(1, args.repeat // 2))
    beyond = m["wall_s"] - m["startup_s"]
    rest = m["total_s"] - m["rollouts_s"] - m["analysis_s"] - m["files_s"]
    sweep_s = m["sweep_s"]
    print(
        f"default map (wmr-fast sweep, {m['robot_steps'] / 1e6:.0f} M robot-steps): wall"
        f" {m['wall_s']:.2f} s, {beyond:.2f} s beyond Python's start-up; rollouts"
        f" {m['rollouts_s']:.2f} s, linear analysis {m['analysis_s']:.2f} s, NetCDF and picture"
        f" {m['files_s']:.2f} s, the rest {rest:.2f} s (imports before the clock:"
        f" {beyond - m['total_s']:.2f} s)"
    )
    print(
        f"  non-rollout share: {1 - m['rollouts_s'] / sweep_s:.1%} of the sweep (setup, tiles,"
        f" analysis), {1 - m['rollouts_s'] / beyond:.1%} of the wall time beyond start-up"
    )
    before, after = memory(1_000_000)
    print(f"B=1,000,000 (N=100): peak RSS {after:.0f} MB (before the call: {before:.0f} MB)")


if __name__ == "__main__":
    main()
