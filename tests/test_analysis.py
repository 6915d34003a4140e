"""The linear analysis against oracles written elsewhere: numpy, python-control, scipy's
integrators and the simulator itself."""

import control
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import wmr_fast as w

BOOK = np.array([[2.0, 0.0, 0.0], [0.0, 5.0, 5.0]])
RNG = np.random.default_rng(20261214)


def spec_a(v: float, om: float) -> np.ndarray:
    return np.array([[0.0, om, 0.0], [-om, 0.0, v], [0.0, 0.0, 0.0]])


SPEC_B = np.array([[-1.0, 0.0], [0.0, 0.0], [0.0, -1.0]])


def sort_eig(z: np.ndarray) -> np.ndarray:
    return z[np.lexsort((-z.imag, -np.round(z.real, 9)))]


def figure_eight_feedforward(t: float, a=(0.7, 0.7), period=30.0) -> tuple[float, float]:
    """``v_r, w_r`` of the book's figure-eight from its analytic derivatives (SPEC §2)."""
    om = 2 * np.pi / period
    dx, dy = a[0] * om * np.cos(om * t), 2 * a[1] * om * np.cos(2 * om * t)
    ddx, ddy = -a[0] * om**2 * np.sin(om * t), -4 * a[1] * om**2 * np.sin(2 * om * t)
    sq = dx * dx + dy * dy
    return float(np.sqrt(sq)), float((dx * ddy - dy * ddx) / sq)


def scipy_monodromy(gains_at, feedforward, period: float) -> np.ndarray:
    """Monodromy of ``e' = (A + B K(t)) e`` by DOP853 at tight tolerances.

    It integrates ``Psi = exp(c t) Phi`` with ``c`` minus the mean of ``trace(A_cl) / 3``, which
    keeps ``Psi`` of order one (``det Psi(P) = 1``) so that the absolute tolerance means something.
    """

    def a_cl(t: float) -> np.ndarray:
        v, om = feedforward(t)
        return spec_a(v, om) + SPEC_B @ gains_at(v, om)

    ts = np.linspace(0.0, period, 2001)
    c = -np.trapezoid([np.trace(a_cl(t)) for t in ts], ts) / (3 * period)

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        return ((a_cl(t) + c * np.eye(3)) @ y.reshape(3, 3)).ravel()

    sol = solve_ivp(rhs, (0.0, period), np.eye(3).ravel(), method="DOP853", rtol=1e-13, atol=1e-16)
    assert sol.success
    return sol.y[:, -1].reshape(3, 3) * np.exp(-c * period)


def pose_from_error(q_r: np.ndarray, e: np.ndarray) -> np.ndarray:
    """The pose whose error against ``q_r`` is ``e`` (SPEC §3 inverted)."""
    th = q_r[2] - e[2]
    c, s = np.cos(th), np.sin(th)
    return np.array([q_r[0] - (c * e[0] - s * e[1]), q_r[1] - (s * e[0] + c * e[1]), th])


def error(q: np.ndarray, q_r: np.ndarray) -> np.ndarray:
    c, s = np.cos(q[2]), np.sin(q[2])
    d = q_r[:2] - q[:2]
    e3 = np.arctan2(np.sin(q_r[2] - q[2]), np.cos(q_r[2] - q[2]))
    return np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1], e3])


# --- linearisation and controllability -----------------------------------------------------------


def test_eigenvalues_of_a_are_zero_and_plus_minus_i_w() -> None:
    v = RNG.uniform(-1, 1, 50)
    om = RNG.uniform(-2, 2, 50)
    a, b = w.linearize(v, om)
    assert a.shape == (50, 3, 3) and b.shape == (50, 3, 2)
    np.testing.assert_array_equal(b, np.broadcast_to(SPEC_B, (50, 3, 2)))
    for i in range(50):
        got = sort_eig(np.linalg.eigvals(a[i]))
        want = sort_eig(np.array([0.0, 1j * om[i], -1j * om[i]]))
        np.testing.assert_allclose(got, want, atol=1e-12)


def test_rank_is_three_unless_standing_still_and_matches_control() -> None:
    v = np.concatenate([RNG.uniform(-1, 1, 20), [0.0, 0.3, 0.0]])
    om = np.concatenate([RNG.uniform(-2, 2, 20), [0.0, 0.0, -0.4]])
    c = w.controllability_matrix(v, om)
    for i in range(len(v)):
        np.testing.assert_allclose(c[i], control.ctrb(spec_a(v[i], om[i]), SPEC_B), atol=1e-15)
    rank = w.controllability_rank(v, om)
    want = np.where((v == 0) & (om == 0), 2, 3)
    np.testing.assert_array_equal(rank, want)
    np.testing.assert_array_equal(rank, [np.linalg.matrix_rank(ci) for ci in c])
    assert w.controllability_rank(0.0, 0.0).shape == ()
    # Along a stopping line: rank 2 where the reference stands.
    stop = w.Reference.line(speed=0.0, duration=1.0)
    assert set(w.controllability_rank(stop.v, stop.w).tolist()) == {2}


def test_closed_loop_and_frozen_poles_match_numpy() -> None:
    ref = w.Reference.figure_eight()
    k = np.array([[2.0, 0.3, -0.2], [0.1, 5.0, 5.0]])
    a_cl = w.closed_loop_matrix(k, ref.v, ref.w)
    want = np.array([spec_a(v, om) + SPEC_B @ k for v, om in zip(ref.v, ref.w, strict=True)])
    np.testing.assert_allclose(a_cl, want, atol=1e-15)
    f = w.frozen_poles(k, ref)
    assert f.poles.shape == (len(ref), 3) and f.poles.dtype == np.complex128
    eig = np.linalg.eigvals(want)
    for i in range(len(ref)):
        np.testing.assert_allclose(sort_eig(f.poles[i]), sort_eig(eig[i]), atol=1e-9)
    assert f.worst_real == pytest.approx(eig.real.max(), abs=1e-9)
    assert f.worst_time == ref.t[f.worst_index]
    # Batched gains broadcast against the speeds.
    many = w.closed_loop_matrix(np.stack([k, 2 * k]), 0.3, 0.7)
    assert many.shape == (2, 3, 3)
    np.testing.assert_allclose(many[1], spec_a(0.3, 0.7) + SPEC_B @ (2 * k))


def test_scheduled_law_uses_its_gain_at_zero_error() -> None:
    ref = w.Reference.figure_eight(duration=5.0)
    f = w.frozen_poles(BOOK, ref, law="scheduled")
    zeta, g = 0.9, 85.0
    for i in range(0, len(ref), 17):
        v, om = ref.v[i], ref.w[i]
        k1 = 2 * zeta * np.sqrt(om**2 + g * v**2)
        k = np.array([[k1, 0, 0], [0, g * v, k1]])
        eig = np.linalg.eigvals(spec_a(v, om) + SPEC_B @ k)
        np.testing.assert_allclose(sort_eig(f.poles[i]), sort_eig(eig), atol=1e-9)


# --- the paper's rule ----------------------------------------------------------------------------


def paper_t_oracle(m: np.ndarray) -> float:
    """The paper's ``t = sigma2 + sigma3 / sigma2`` from numpy's characteristic polynomial:
    the real cube root where the radicand is real, numpy's principal one where it is not."""
    _, a, b, c = np.poly(m)
    p, q = b - a * a / 3, 2 * a**3 / 27 - a * b / 3 + c
    disc = q * q / 4 + p**3 / 27
    s3 = -p / 3
    if disc >= 0:
        s2 = np.cbrt(-q / 2 + np.sqrt(disc))
        return float(s2 + s3 / s2)
    s2c = complex(-q / 2, np.sqrt(-disc)) ** (1 / 3)
    return float((s2c + s3 / s2c).real)


@pytest.mark.parametrize(
    "k",
    [
        [[3.0, 0.2, 0.1], [0.3, 4.0, 5.0]],  # the paper's matrix has three real poles
        [[3.0, 0.2, 0.1], [0.3, -4.0, 5.0]],  # one real pole and a complex pair
        [[2.0, 0.0, 0.0], [0.0, 5.0, 5.0]],
    ],
)
def test_paper_t_is_cardano_on_the_papers_matrix(k: list[list[float]]) -> None:
    ref = w.Reference.figure_eight()
    kk = np.array(k)
    p = w.paper_criterion(kk, ref)
    for i in range(0, len(ref), 13):
        v, om = ref.v[i], ref.w[i]
        # The paper's eq. 15 as printed (last row +k21 +k22 +k23), with its k23 = 0.
        m = np.array([[-kk[0, 0], om - kk[0, 1], -kk[0, 2]], [-om, 0, v], [kk[1, 0], kk[1, 1], 0]])
        assert p.t[i] == pytest.approx(paper_t_oracle(m), abs=1e-9)
        # lambda1 = -k11/3 + t is a pole of that matrix.
        assert np.abs(np.linalg.eigvals(m) - (-kk[0, 0] / 3 + p.t[i])).min() < 1e-6
        bound = 3 * p.t[i] if p.t[i] > 0 else -1.5 * p.t[i]
        assert p.bound[i] == pytest.approx(bound)
        assert p.ok[i] == (kk[0, 0] > bound)
    assert p.holds == bool(p.ok.all())


def test_the_papers_rule_rejects_the_book_gains_that_work() -> None:
    ref = w.Reference.figure_eight()
    p = w.paper_criterion(BOOK, ref)
    assert not p.holds and p.frozen_ok.all()
    assert w.frozen_poles(BOOK, ref).worst_real < 0
    assert abs(w.floquet_multipliers(BOOK, ref)[0]) < 1
    assert w.sampled_spectral_radius(BOOK, ref) < 1


# --- Floquet -------------------------------------------------------------------------------------


@pytest.mark.parametrize("law", ["linear", "scheduled"])
def test_floquet_matches_scipy_on_the_figure_eight(law: str) -> None:
    ref = w.Reference.figure_eight()
    k = np.array([[0.5, 0.1, 0.0], [0.0, 2.0, 1.0]])
    if law == "linear":

        def gains_at(v: float, om: float) -> np.ndarray:
            return k
    else:

        def gains_at(v: float, om: float) -> np.ndarray:
            k1 = 2 * 0.9 * np.sqrt(om**2 + 85.0 * v**2)
            return np.array([[k1, 0, 0], [0, 85.0 * v, k1]])

    phi = scipy_monodromy(gains_at, figure_eight_feedforward, 30.0)
    want = np.linalg.eigvals(phi)
    want = want[np.argsort(-np.abs(want))]
    got = w.floquet_multipliers(k, ref, law=law)
    rho = abs(want[0])
    assert abs(got[0]) == pytest.approx(rho, rel=1e-10, abs=0)
    # The smaller multipliers are resolved only relative to the largest, by any integrator.
    np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-10 * rho)


def test_floquet_converges_to_scipy_for_stiff_gains_with_more_steps() -> None:
    ref = w.Reference.figure_eight()
    k = np.array([[10.0, 0.0, 0.0], [0.0, 5.0, 20.0]])
    phi = scipy_monodromy(lambda v, om: k, figure_eight_feedforward, 30.0)
    rho = np.abs(np.linalg.eigvals(phi)).max()
    err = [abs(abs(w.floquet_multipliers(k, ref, steps=s)[0]) - rho) / rho for s in (600, 1200)]
    assert err[1] < 1e-9 and err[1] < err[0] / 20  # sixth order: 64 times smaller in theory


def test_floquet_on_a_circle_is_the_exponential_of_the_constant_loop() -> None:
    from scipy.linalg import expm

    ref = w.Reference.circle(radius=0.8, period=12.0, duration=12.0)
    k = np.array([[0.3, 0.1, 0.0], [0.0, 0.8, 0.4]])
    v, om = ref.v[0], ref.w[0]
    want = np.linalg.eigvals(expm((spec_a(v, om) + SPEC_B @ k) * 12.0))
    want = want[np.argsort(-np.abs(want))]
    np.testing.assert_allclose(w.floquet_multipliers(k, ref), want, rtol=1e-11)


# --- the sampled loop ----------------------------------------------------------------------------


def fd_jacobian(ref: w.Reference, k: np.ndarray, law: str, h: float = 1e-6) -> np.ndarray:
    """``d e_1 / d e_0`` at zero error, by central differences of ``simulate``."""
    q0 = np.array([ref.x[0], ref.y[0], ref.theta[0]])
    q1 = np.array([ref.x[1], ref.y[1], ref.theta[1]])
    errs = np.vstack([s * h * np.eye(3) for s in (1.0, -1.0)])
    poses = np.array([pose_from_error(q0, e) for e in errs])
    r = w.simulate(ref, k, poses, law=law, record=True, threads=1)
    assert r.poses is not None
    e1 = np.array([error(p, q1) for p in r.poses[:, 1]])
    return (e1[:3] - e1[3:]).T / (2 * h)


@pytest.mark.parametrize("law", ["linear", "scheduled", "nonlinear"])
def test_step_jacobian_matches_finite_differences_of_simulate(law: str) -> None:
    ref = w.Reference.figure_eight()
    k = np.array([[2.0, 0.4, -0.3], [0.2, 5.0, 5.0]])
    jac = w.step_jacobians(k, ref, law=law)
    assert jac.shape == (ref.steps, 3, 3)
    for step in (0, 150, 611):
        # From sample `step` on, as its own reference: the feedforward arrays are kept exactly.
        s = slice(step, None)
        tail = w.Reference.from_arrays(
            ref.t[s], ref.x[s], ref.y[s], ref.theta[s], ref.v[s], ref.w[s]
        )
        np.testing.assert_allclose(jac[step], fd_jacobian(tail, k, law), atol=2e-7)


def test_sampled_radius_crosses_one_at_k_ts_two_and_simulate_agrees() -> None:
    ref = w.Reference.figure_eight()

    def gains(k11: float) -> np.ndarray:
        return np.array([[k11, 0.0, 0.0], [0.0, 5.0, 5.0]])

    def rho(k11: float) -> float:
        return w.sampled_spectral_radius(gains(k11), ref)

    lo, hi = 1.5 / ref.ts, 2.5 / ref.ts
    assert rho(lo) < 1 < rho(hi)
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if rho(mid) < 1 else (lo, mid)
    edge = 0.5 * (lo + hi)
    assert edge == pytest.approx(2 / ref.ts, rel=0.01)

    q0 = pose_from_error(np.array([ref.x[0], ref.y[0], ref.theta[0]]), np.array([0.01, 0.01, 0.01]))
    below = w.simulate(ref, gains(0.98 * edge), q0)
    beyond = w.simulate(ref, gains(1.02 * edge), q0)
    assert not below.diverged[0] and beyond.diverged[0]


# --- the batched map -----------------------------------------------------------------------------


@pytest.mark.parametrize("law", ["linear", "scheduled", "nonlinear"])
def test_linear_map_agrees_with_the_functions(law: str) -> None:
    ref = w.Reference.figure_eight()
    rows = np.array(
        [[2, 0, 0, 0, 5, 5], [10, 0.5, 0, 0.1, 3, 2], [70, 0, 0, 0, 5, 5], [0.5, 0, 0, 0, 2, 1]],
        dtype=float,
    )
    m = w.linear_map(ref, rows, law=law, threads=1)
    assert set(m) == {"frozen_max_real", "sampled_spectral_radius", "paper_ok", "floquet_radius"}
    assert m["paper_ok"].dtype == np.bool_
    for again in (rows.reshape(-1, 2, 3), np.asfortranarray(rows)):
        for key, val in w.linear_map(ref, again, law=law, threads=2).items():
            np.testing.assert_array_equal(val, m[key])
    for i, row in enumerate(rows):
        k = row.reshape(2, 3)
        assert m["frozen_max_real"][i] == w.frozen_poles(k, ref, law=law).worst_real
        assert m["sampled_spectral_radius"][i] == w.sampled_spectral_radius(k, ref, law=law)
        assert m["paper_ok"][i] == w.paper_criterion(k, ref, law=law).holds
        fm = abs(w.floquet_multipliers(k, ref, law=law)[0])
        assert m["floquet_radius"][i] == pytest.approx(fm, rel=1e-13)
    line = w.linear_map(w.Reference.line(), rows[:2])
    assert np.isnan(line["floquet_radius"]).all()


def test_linear_map_over_a_map_sized_grid_shows_both_sampled_bounds() -> None:
    # Speed lives in the benches; here the 48x48 grid of the default map must show the analytic
    # boundaries of the sampled loop: k11*Ts = 2 (e1 channel) and k23*Ts = 2 (e3 channel).
    ref = w.Reference.figure_eight()
    k11, k23 = np.meshgrid(np.linspace(0, 80, 48), np.linspace(0, 80, 48), indexing="ij")
    rows = np.zeros((k11.size, 6))
    rows[:, 0], rows[:, 4], rows[:, 5] = k11.ravel(), 5.0, k23.ravel()
    rho = w.linear_map(ref, rows)["sampled_spectral_radius"].reshape(48, 48)
    bound = 2 / ref.ts
    assert (rho[(k11 > 1.05 * bound) | (k23 > 1.05 * bound)] > 1).all()
    inside = (k11 >= 1) & (k11 <= 0.8 * bound) & (k23 >= 1) & (k23 <= 0.8 * bound)
    assert (rho[inside] < 1).all()


# --- bad input -----------------------------------------------------------------------------------


def test_bad_input_names_the_argument() -> None:
    ref = w.Reference.figure_eight(duration=3.0)
    with pytest.raises(ValueError, match="gains"):
        w.frozen_poles(np.zeros(5), ref)
    with pytest.raises(ValueError, match="gains"):
        w.sampled_spectral_radius([[np.nan, 0, 0], [0, 5, 5]], ref)
    with pytest.raises(ValueError, match="gains"):
        w.linear_map(ref, np.zeros((3, 5)))
    with pytest.raises(ValueError, match="gains"):
        w.linear_map(ref, [[np.inf, 0, 0, 0, 0, 0]])
    with pytest.raises(ValueError, match="w_r"):
        w.linearize(np.zeros(3), np.zeros(4))
    with pytest.raises(ValueError, match="v_r"):
        w.controllability_rank([np.nan], [0.0])
    with pytest.raises(ValueError, match="reference"):
        w.floquet_multipliers(BOOK, w.Reference.line())
    with pytest.raises(ValueError, match="steps"):
        w.floquet_multipliers(BOOK, ref, steps=0)
    with pytest.raises(ValueError, match="law"):
        w.linear_map(ref, np.zeros((1, 6)), law="pid")
    with pytest.raises(ValueError, match="law"):
        w.paper_criterion(BOOK, ref, law="pid")
    with pytest.raises(ValueError, match="threads"):
        w.linear_map(ref, np.zeros((1, 6)), threads=0)
    with pytest.raises(ValueError, match="threads"):
        w._core.linear_map(ref, np.zeros((1, 6)), threads=0)
    with pytest.raises(ValueError, match="gains"):
        w._core.linear_map(ref, np.zeros((2, 5)))
    with pytest.raises(ValueError, match="gains: must be C-contiguous"):
        w._core.linear_map(ref, np.asfortranarray(np.ones((3, 6))))
    with pytest.raises(TypeError, match="reference"):
        w.frozen_poles(BOOK, "figure-eight")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="gains"):
        w.frozen_poles("2 5 5", ref)
    with pytest.raises(ValueError, match="tol"):
        w.controllability_rank(0.3, 0.1, tol=-1.0)


# --- the command line ----------------------------------------------------------------------------


def test_cli_analyze_prints_the_table_and_json(capsys: pytest.CaptureFixture[str]) -> None:
    import json

    from wmr_fast.cli import main

    assert main(["analyze", "--k11", "3", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    ref = w.Reference.figure_eight()
    k = [[3.0, 0.0, 0.0], [0.0, 5.0, 5.0]]
    assert r["sampled_spectral_radius"] == w.sampled_spectral_radius(k, ref)
    assert r["frozen"]["worst_real"] == w.frozen_poles(k, ref).worst_real
    assert r["paper_rule"]["holds"] == w.paper_criterion(k, ref).holds
    assert r["floquet_multipliers"][0]["abs"] == abs(w.floquet_multipliers(k, ref)[0])
    assert r["controllability_rank"] == {"min": 3, "max": 3}
    assert main(["analyze", "--reference", "line"]) == 0
    out = capsys.readouterr().out
    assert "not periodic" in out and "sampled loop" in out and "paper's rule" in out
    # What each verdict means is said next to them.
    assert "neither is a\n" in out and "stability verdict" in out and "exact linear" in out


@pytest.mark.parametrize(
    ("argv", "law"),
    [
        (["--law", "ramsete", "--law-param", "zeta=0.9"], w.Law.ramsete(zeta=0.9)),
        (["--law", "ltv"], w.Law.ltv()),
        (["--law", "lqr", "--law-param", "r2=4"], w.Law.lqr(r=(1.0, 4.0))),
    ],
)
def test_cli_analyze_takes_the_peer_laws(
    argv: list[str], law: w.Law, capsys: pytest.CaptureFixture[str]
) -> None:
    import json

    from wmr_fast.cli import main

    assert main(["analyze", "--speed", "0.15", *argv, "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    # --speed sets the period (the speed at t = 0 is (2 pi / P) hypot(ax, 2 ay)), one of it run
    ref = w.Reference.figure_eight(period=2 * np.pi * np.hypot(0.7, 1.4) / 0.15)
    zero = np.zeros((2, 3))
    assert r["law"] == law.name and r["law_params"] == law.params()
    assert r["sampled_spectral_radius"] == w.sampled_spectral_radius(zero, ref, law=law)
    assert r["paper_rule"] is None  # a rule on the book's k11
    if law.name == "ramsete":
        z = w.floquet_multipliers(zero, ref, law=law)
        assert [m["abs"] for m in r["floquet_multipliers"]] == [float(abs(x)) for x in z]
    else:  # per-sample gains: no continuous-time multipliers
        assert r["floquet_multipliers"] is None
    assert main(["analyze", "--speed", "0.15", *argv]) == 0
    out = capsys.readouterr().out
    assert f"law              {law.name} (" in out and "paper's rule     n/a" in out


@pytest.mark.parametrize(
    "argv",
    [
        ["analyze", "--k11", "nan"],
        ["analyze", "--reference", "square"],
        ["analyze", "--law", "pid"],
    ],
)
def test_cli_analyze_bad_input_is_one_line_and_status_2(
    argv: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    from wmr_fast.cli import main

    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("wmr-fast: error:")
