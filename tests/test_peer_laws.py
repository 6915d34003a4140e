"""The peer laws (SPEC §10) against the peers themselves: robotpy-wpimath's ``RamseteController``
and ``LTVUnicycleController``, scipy's Riccati solver, WPILib's own LTV unit test replayed, and an
independent NumPy recursion for the time-varying LQR."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg as sla
from spec import sinc, wrap

import wmr_fast as w
from wmr_fast import Law, analysis

wpimath = pytest.importorskip("wpimath")
from wpimath.controller import LTVUnicycleController, RamseteController  # noqa: E402
from wpimath.geometry import Pose2d, Rotation2d, Twist2d  # noqa: E402
from wpimath.trajectory import TrajectoryConfig, TrajectoryGenerator  # noqa: E402

TS = 0.02


def ref_poses(ref: w.Reference) -> np.ndarray:
    return np.stack([ref.x, ref.y, ref.theta], axis=1)


def cases(n: int = 40, seed: int = 3) -> list[tuple[np.ndarray, np.ndarray, float, float]]:
    """Random (robot pose, reference pose, v_r, w_r), with a stop, a reverse and a fast one."""
    g = np.random.default_rng(seed)
    out = []
    for i in range(n):
        ref = np.array([g.uniform(-5, 5), g.uniform(-5, 5), g.uniform(-math.pi, math.pi)])
        pose = ref + np.array([g.normal(0, 0.3), g.normal(0, 0.3), g.normal(0, 0.6)])
        v_r = [0.0, -1.234, 8.5][i] if i < 3 else g.uniform(-3, 3)
        w_r = 0.0 if i == 0 else g.uniform(-2, 2)
        out.append((pose, ref, v_r, w_r))
    return out


def first_command(law: Law, pose, ref, v_r: float, w_r: float) -> np.ndarray:
    """Our law's command at step 0 (no limits: the driven input is the command)."""
    r = w.Reference.from_arrays(
        [0.0, TS, 2 * TS],
        [ref[0]] * 3,
        [ref[1]] * 3,
        [ref[2]] * 3,
        [v_r] * 3,
        [w_r] * 3,
    )
    out = w.simulate(r, np.zeros((2, 3)), np.asarray(pose)[None], law=law, record=True)
    return out.inputs[0, 0]


def pose2d(p) -> Pose2d:
    return Pose2d(float(p[0]), float(p[1]), Rotation2d(float(p[2])))


def ltv_k(v: float, q, r, dt: float = TS) -> np.ndarray:
    """SPEC §10's LTV gain by scipy: expm discretisation and scipy's DARE."""
    a = np.zeros((3, 3))
    a[1, 2] = v if abs(v) >= 1e-4 else 1e-4
    b = np.array([[1.0, 0.0], [0.0, 0.0], [0.0, 1.0]])
    m = np.zeros((5, 5))
    m[:3, :3], m[:3, 3:] = a, b
    p = sla.expm(m * dt)
    ad, bd = p[:3, :3], p[:3, 3:]
    qm, rm = np.diag(1 / np.square(q)), np.diag(1 / np.square(r))
    s = sla.solve_discrete_are(ad, bd, qm, rm)
    return np.linalg.solve(bd.T @ s @ bd + rm, bd.T @ s @ ad)


def table_k(v: float, q, r, max_v: float = 9.0) -> np.ndarray:
    """WPILib 2026's table: exact gains at ``-max_v, -max_v + 0.01, ...`` (float accumulation,
    below ``max_v``), linearly interpolated, clamped at the ends."""
    keys = []
    x = -max_v
    while x < max_v:
        keys.append(x)
        x += 0.01
    i = int(np.searchsorted(keys, v))
    if i == 0:
        return ltv_k(keys[0], q, r)
    if i == len(keys):
        return ltv_k(keys[-1], q, r)
    lo, hi = keys[i - 1], keys[i]
    t = (v - lo) / (hi - lo)
    return ltv_k(lo, q, r) + t * (ltv_k(hi, q, r) - ltv_k(lo, q, r))


def robot_error(pose, ref) -> np.ndarray:
    c, s = math.cos(pose[2]), math.sin(pose[2])
    dx, dy = ref[0] - pose[0], ref[1] - pose[1]
    return np.array([c * dx + s * dy, -s * dx + c * dy, wrap(np.array(ref[2] - pose[2]))])


@pytest.mark.parametrize(("b", "zeta"), [(2.0, 0.7), (10.0, 0.3), (0.5, 0.95)])
def test_ramsete_equals_wpilib(b: float, zeta: float) -> None:
    ctrl = RamseteController(b, zeta)
    for pose, ref, v_r, w_r in cases():
        want = ctrl.calculate(pose2d(pose), pose2d(ref), v_r, w_r)
        got = first_command(Law.ramsete(b=b, zeta=zeta), pose, ref, v_r, w_r)
        np.testing.assert_allclose(got, [want.vx, want.omega], rtol=1e-12, atol=1e-12)


def test_ltv_gains_equal_the_exact_riccati_solution() -> None:
    q, r = (0.1, 0.2, 1.5), (1.5, 3.0)
    ref = w.Reference.figure_eight(ts=TS)
    k = analysis.law_gains(ref, law=Law.ltv(q=q, r=r))
    for i in range(0, ref.steps, 37):
        want = ltv_k(float(ref.v[i]), q, r)
        np.testing.assert_allclose(k[i], want, rtol=1e-9, atol=1e-9 * np.abs(want).max())


def test_ltv_equals_the_re_derivation_and_wpilib_within_its_table() -> None:
    q, r = (0.0625, 0.125, 2.0), (1.0, 2.0)
    ctrl = LTVUnicycleController(q, r, TS, 9.0)
    for pose, ref, v_r, w_r in cases():
        got = first_command(Law.ltv(q=q, r=r), pose, ref, v_r, w_r)
        e = robot_error(pose, ref)
        want = np.array([v_r, w_r]) + ltv_k(v_r, q, r) @ e
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)
        # WPILib interpolates K in a table 0.01 m/s apart: it is that table's law to rounding,
        # and ours differs from it by the interpolation's error alone.
        peer = ctrl.calculate(pose2d(pose), pose2d(ref), v_r, w_r)
        peer_a = np.array([peer.vx, peer.omega])
        table = np.array([v_r, w_r]) + table_k(v_r, q, r) @ e
        np.testing.assert_allclose(peer_a, table, rtol=1e-9, atol=1e-9)
        bound = np.abs((table_k(v_r, q, r) - ltv_k(v_r, q, r)) @ e)
        assert (np.abs(got - peer_a) <= bound + 1e-9).all()
        # (That error is largest at low speed, where k23 = sqrt(1 + 32|v|) bends most, and
        # between -0.01 m/s and 0, where WPILib's k22 sweeps from -15.8 to +15.8.)


def test_replays_wpilibs_own_ltv_test() -> None:
    """``LTVUnicycleControllerTest.cpp``: a 30 s trajectory, no limits, exact-arc poses."""
    q, r = (0.0625, 0.125, 2.5), (4.0, 4.0)
    cfg = TrajectoryConfig(8.8, 0.1)
    traj = TrajectoryGenerator.generateTrajectory(
        Pose2d(2.75, 22.521, Rotation2d(0)), [], Pose2d(24.73, 19.68, Rotation2d(5.846)), cfg
    )
    ref = w.Reference.from_wpilib(traj, ts=TS)
    start = np.array([2.7, 23.0, 0.0])
    ours = w.simulate(ref, np.zeros((2, 3)), start[None], law=Law.ltv(q=q, r=r), record=True)
    poses = ours.poses[0]

    # WPILib's loop on WPILib's controller, on the same samples.
    ctrl = LTVUnicycleController(q, r, TS, 9.0)
    poses_r = ref_poses(ref)
    p = pose2d(start)
    peer = [start]
    for k in range(ref.steps):
        s = ctrl.calculate(p, pose2d(poses_r[k]), float(ref.v[k]), float(ref.w[k]))
        p = p.exp(Twist2d(s.vx * TS, 0.0, s.omega * TS))
        peer.append(np.array([p.x, p.y, p.rotation().radians()]))
    peer_a = np.array(peer)
    # The test's own criterion: the robot ends on the trajectory's end (its heading within
    # 1e-3 rad: WPILib's loop on these samples ends 2e-4 rad off too).
    end = poses_r[-1]
    assert np.hypot(*(poses[-1, :2] - end[:2])) < 1e-4
    assert abs(wrap(np.array(poses[-1, 2] - end[2]))) < 1e-3
    # Exact gains against WPILib's interpolated ones: the paths agree to the table's error.
    assert np.abs(poses[:, :2] - peer_a[:, :2]).max() < 2e-4
    assert np.abs(wrap(poses[:, 2] - peer_a[:, 2])).max() < 1e-3

    # The same loop in NumPy with scipy's exact gains: ours to rounding.
    p = start.copy()
    mine = [p]
    for k in range(ref.steps):
        e = robot_error(p, poses_r[k])
        v, om = np.array([ref.v[k], ref.w[k]]) + ltv_k(float(ref.v[k]), q, r) @ e
        half = om * TS / 2
        d = v * TS * sinc(np.array(half))
        p = np.array(
            [
                p[0] + d * math.cos(p[2] + half),
                p[1] + d * math.sin(p[2] + half),
                wrap(np.array(p[2] + om * TS)),
            ]
        )
        mine.append(p)
    np.testing.assert_allclose(poses, np.array(mine), rtol=0, atol=1e-8)


def spec_step(ref: w.Reference, k: int, e: np.ndarray, u_b: np.ndarray) -> np.ndarray:
    """SPEC §7's step from error ``e`` with feedback ``u_b`` (limits off), in NumPy."""
    xr, yr, thr = ref.x[k], ref.y[k], ref.theta[k]
    th = thr - e[2]
    c, s = math.cos(th), math.sin(th)
    x = xr - (c * e[0] - s * e[1])
    y = yr - (s * e[0] + c * e[1])
    v = ref.v[k] * math.cos(e[2]) + u_b[0]
    om = ref.w[k] + u_b[1]
    half = om * ref.ts / 2
    d = v * ref.ts * sinc(np.array(half))
    x, y, th = x + d * math.cos(th + half), y + d * math.sin(th + half), th + om * ref.ts
    nxt = (ref.x[k + 1], ref.y[k + 1], ref.theta[k + 1])
    c, s = math.cos(th), math.sin(th)
    dx, dy = nxt[0] - x, nxt[1] - y
    return np.array([c * dx + s * dy, -s * dx + c * dy, nxt[2] - th])


def test_lqr_gains_equal_a_numpy_backward_recursion() -> None:
    q, r = (0.1, 0.1, 0.5), (0.8, 1.5)
    ref = w.Reference.figure_eight(ts=0.05, duration=12.0)
    qm, rm = np.diag(1 / np.square(q)), np.diag(1 / np.square(r))
    h = 1e-6

    def jacobians(k: int) -> tuple[np.ndarray, np.ndarray]:
        a = np.zeros((3, 3))
        b = np.zeros((3, 2))
        for j in range(3):
            dp, dm = np.zeros(3), np.zeros(3)
            dp[j], dm[j] = h, -h
            a[:, j] = (spec_step(ref, k, dp, np.zeros(2)) - spec_step(ref, k, dm, np.zeros(2))) / (
                2 * h
            )
        for j in range(2):
            dp, dm = np.zeros(2), np.zeros(2)
            dp[j], dm[j] = h, -h
            b[:, j] = (spec_step(ref, k, np.zeros(3), dp) - spec_step(ref, k, np.zeros(3), dm)) / (
                2 * h
            )
        return a, b

    n = ref.steps
    a, b = jacobians(n - 1)
    s = sla.solve_discrete_are(a, b, qm, rm)
    want = np.zeros((n, 2, 3))
    for k in range(n - 1, -1, -1):
        a, b = jacobians(k)
        kk = np.linalg.solve(rm + b.T @ s @ b, b.T @ s @ a)
        s = qm + a.T @ s @ (a - b @ kk)
        want[k] = -kk
    got = analysis.law_gains(ref, law=Law.lqr(q=q, r=r))
    np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-6 * np.abs(want).max())


def test_lqr_stabilises_the_sampled_loop_and_beats_ltv_on_its_own_cost() -> None:
    """On small errors (limits off) the LQR's quadratic cost is at most the LTV law's, both with
    the same weights: it is the optimum of the sampled loop's linearisation."""
    q, r = (0.0625, 0.125, 2.0), (1.0, 2.0)
    ref = w.Reference.figure_eight(ts=0.05)
    assert analysis.sampled_spectral_radius(np.zeros((2, 3)), ref, law=Law.lqr(q=q, r=r)) < 1
    qm, rm = np.diag(1 / np.square(q)), np.diag(1 / np.square(r))
    g = np.random.default_rng(1)
    errors = g.normal(0, 1e-3, (32, 3))
    poses_r = ref_poses(ref)
    starts = np.array([poses_r[0] - e for e in errors])  # small offsets of the start
    cost = {}
    for law in (Law.lqr(q=q, r=r), Law.ltv(q=q, r=r)):
        out = w.simulate(ref, np.zeros((2, 3)), starts, law=law, record=True)
        ks = analysis.law_gains(ref, law=law)
        total = 0.0
        for b in range(len(starts)):
            for k in range(ref.steps):
                e = robot_error(out.poses[b, k], poses_r[k])
                u = ks[k] @ e
                total += e @ qm @ e + u @ rm @ u
        cost[law.name] = total
    assert cost["lqr"] <= cost["ltv"] * (1 + 1e-6), cost


def test_peer_laws_refuse_bad_constants() -> None:
    for bad, name in [
        (lambda: Law.ramsete(b=0.0), "b"),
        (lambda: Law.ramsete(b=float("nan")), "b"),
        (lambda: Law.ramsete(zeta=1.0), "zeta"),
        (lambda: Law.ramsete(zeta=0.0), "zeta"),
        (lambda: Law.ltv(q=(0.1, 0.0, 1.0)), "q2"),
        (lambda: Law.lqr(r=(1.0, -1.0)), "r2"),
        (lambda: Law.ltv(r=(float("inf"), 1.0)), "r1"),
    ]:
        with pytest.raises(ValueError, match=name):
            bad()
    with pytest.raises(TypeError, match="q"):
        Law.ltv(q=(0.1, 0.2))  # type: ignore[arg-type]
    # The extension checks too (its own callers).
    ref = w.Reference.figure_eight()
    with pytest.raises(ValueError, match="zeta"):
        w._core.law_gains(ref, np.zeros(6), law="ramsete", zeta=1.5)
    with pytest.raises(ValueError, match="q1"):
        w._core.law_gains(ref, np.zeros(6), law="lqr", q=(-1.0, 1.0, 1.0))


def test_ramsete_keeps_its_error_where_the_reference_stops() -> None:
    """RAMSETE's k = 2 zeta sqrt(w_r^2 + b v_r^2) vanishes at rest: on a line from rest to rest
    it keeps the error it has when the reference stops, where a constant K and LTV take it out
    (docs/MODEL.md, "Laws"). The numbers are the ones the doc gives."""
    from pathlib import Path

    from wmr_fast.cli.options import reference_from

    ref = reference_from({"reference": str(Path(__file__).parent.parent / "docs/line-stop.toml")})
    assert ref.v[-1] == 0.0
    p0 = [[ref.x[0] - 0.1, ref.y[0] + 0.1, ref.theta[0] + 0.3]]
    k = [[1.0, 0.0, 0.0], [0.0, 5.0, 5.0]]
    run = {law: w.simulate(ref, k, p0, law=law, robot=w.Robot.small())
           for law in ("ramsete", "linear", "ltv")}  # fmt: skip
    e = run["ramsete"].final_error[0]
    assert not run["ramsete"].converged[0]
    assert 0.035 < math.hypot(e[0], e[1]) < 0.045 and 0.07 < abs(e[2]) < 0.08
    for law in ("linear", "ltv"):
        f = run[law].final_error[0]
        assert run[law].converged[0] and math.hypot(f[0], f[1]) < 0.013 and abs(f[2]) < 0.013
