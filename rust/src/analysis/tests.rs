//! The linear analysis against finite differences, Schur, the exponential and each other.

use super::eigen::{dense_spectral_radius, spectral_radius};
use super::floquet::{expm, halvings};
use super::lanes::Lanes;
use super::*;
use crate::reference::Reference;
use crate::robot::arc_step;
use crate::tracking::{pose_from_error, tracking_error};
use nalgebra::{DMatrix, Matrix3};
use proptest::prelude::*;

use crate::control::EVERY_LAW as LAWS;
const BOOK: Gains = [2.0, 0.0, 0.0, 0.0, 5.0, 5.0];

fn fig8() -> Reference {
    Reference::figure_eight(0.033, 30.0, [1.1, 0.9], [0.7, 0.7], 30.0, 1).unwrap()
}

fn sorted_schur(m: &Matrix3<f64>) -> Vec<C64> {
    let mut z: Vec<C64> = m.complex_eigenvalues().iter().copied().collect();
    z.sort_by(|x, y| y.re.total_cmp(&x.re).then(y.im.total_cmp(&x.im)));
    z
}

#[test]
fn eigenvalues_of_a_are_zero_and_plus_minus_i_w() {
    for (v, w) in [(0.3, 0.7), (-0.2, -1.5), (0.0, 2.0), (1.0, 0.0)] {
        let (a, _) = linearize(v, w);
        let z = eigenvalues3(&a);
        for want in [C64::new(0.0, w), C64::new(0.0, 0.0), C64::new(0.0, -w)] {
            assert!(
                z.iter().any(|g| (g - want).norm() < 1e-12),
                "{v} {w}: {z:?}"
            );
        }
    }
}

#[test]
fn rank_is_three_unless_standing_still() {
    assert_eq!(controllability_rank(0.0, 0.0, RANK_RTOL), 2);
    for (v, w) in [(0.3, 0.0), (0.0, 0.4), (-0.2, 1.0), (1e-6, 0.0)] {
        assert_eq!(controllability_rank(v, w, RANK_RTOL), 3, "{v} {w}");
    }
    // A tolerance above the small singular value drops it.
    assert_eq!(controllability_rank(1e-6, 0.0, 1e-3), 2);
}

#[test]
fn closed_loop_has_the_spec_signs_and_the_paper_does_not() {
    let k = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
    let (v, w) = (0.3, 0.7);
    let want = Matrix3::new(-1.0, w - 2.0, -3.0, -w, 0.0, v, -4.0, -5.0, -6.0);
    assert_eq!(closed_loop(&k, v, w), want);
    let p = paper_matrix(&k, v, w);
    assert_eq!(p.fixed_rows::<2>(0), want.fixed_rows::<2>(0));
    assert_eq!(p.row(2), -want.row(2));
}

proptest! {
    #[test]
    fn closed_form_eigenvalues_match_schur(m in proptest::array::uniform9(-5.0..5.0f64)) {
        let m = Matrix3::from_row_slice(&m);
        let ours = eigenvalues3(&m);
        let theirs = sorted_schur(&m);
        for (a, b) in ours.iter().zip(&theirs) {
            prop_assert!((a - b).norm() < 1e-8 * (1.0 + m.norm()), "{ours:?} vs {theirs:?}");
        }
    }

    #[test]
    fn halvings_bring_the_norm_to_one_half(x in 1e-3..1e6f64) {
        let s = halvings(x) as i32;
        prop_assert!(x / 2f64.powi(s) <= 0.5);
        prop_assert!(s == 0 || x / 2f64.powi(s - 1) > 0.5);
    }

    #[test]
    fn expm_matches_nalgebra_in_every_lane(
        m in proptest::array::uniform9(-20.0..20.0f64), s in 0.001..1.0f64,
    ) {
        // Lanes of different norms (different squaring counts) side by side.
        let lanes: Lanes<3> = std::array::from_fn(|i| [m[i] * s, m[i] * 0.01, m[8 - i] * 0.2]);
        let e = expm(&lanes);
        for l in 0..3 {
            let one: Lanes<1> = std::array::from_fn(|i| [lanes[i][l]]);
            let single = expm(&one);
            let theirs = Matrix3::from_fn(|i, j| lanes[3 * i + j][l]).exp();
            for i in 0..9 {
                prop_assert_eq!(e[i][l].to_bits(), single[i][0].to_bits());
                let t = theirs[(i / 3, i % 3)];
                prop_assert!((e[i][l] - t).abs() <= 1e-12 * theirs.norm(), "{} {}", l, i);
            }
        }
    }
}

#[test]
fn cubic_handles_repeated_and_zero_roots() {
    // (λ − 1)³, λ³, λ²(λ + 2), (λ − 2)(λ² + 1).
    for (abc, want) in [
        ((-3.0, 3.0, -1.0), [1.0, 1.0, 1.0]),
        ((0.0, 0.0, 0.0), [0.0, 0.0, 0.0]),
        ((2.0, 0.0, 0.0), [0.0, 0.0, -2.0]),
    ] {
        let mut z = cubic_roots(abc.0, abc.1, abc.2);
        z.sort_by(|x, y| y.re.total_cmp(&x.re));
        for (g, w) in z.iter().zip(want) {
            assert!((g - C64::new(w, 0.0)).norm() < 1e-5, "{abc:?}: {z:?}");
        }
    }
    let z = cubic_roots(-2.0, 1.0, -2.0);
    assert!(z.iter().any(|r| (r - C64::new(2.0, 0.0)).norm() < 1e-14));
    assert!(z.iter().any(|r| (r - C64::new(0.0, 1.0)).norm() < 1e-14));
}

#[test]
fn frozen_poles_along_a_circle_are_constant_and_match_schur() {
    let c = Reference::circle(0.05, 5.0, [0.0, 0.0], 1.0, 5.0, 1).unwrap();
    let f = frozen_poles(&c, &Law::Linear, &BOOK).unwrap();
    assert_eq!(f.poles.len(), c.t.len());
    let want = sorted_schur(&closed_loop(&BOOK, c.v[0], c.w[0]));
    for p in &f.poles {
        for (a, b) in p.iter().zip(&want) {
            assert!((a - b).norm() < 1e-12);
        }
    }
    assert!((f.worst_real - want[0].re).abs() < 1e-12);
}

#[test]
fn paper_t_is_the_papers_real_eigenvalue() {
    // With one real root, −k11/3 + t is the real eigenvalue of eq. 15 with k23 = 0.
    let r = fig8();
    let k = [2.0, 0.3, 0.1, 0.2, 5.0, 5.0];
    for i in (0..r.t.len()).step_by(37) {
        let (v, w) = (r.v[i], r.w[i]);
        let mut k0 = k;
        k0[5] = 0.0;
        let z = sorted_schur(&paper_matrix(&k0, v, w));
        let t = paper_t(&k, v, w);
        let lambda = -k[0] / 3.0 + t;
        let complex_pair = z.iter().filter(|x| x.im.abs() > 1e-9).count() == 2;
        if complex_pair {
            assert!(z.iter().any(|x| (x - C64::new(lambda, 0.0)).norm() < 1e-9));
        }
        // With three real roots, t = 2 Re σ2 is one of them too (the trigonometric root).
        assert!(
            z.iter().any(|x| (x.re - lambda).abs() < 1e-9),
            "{z:?} vs {lambda}"
        );
        let (_, bound, ok) = paper_rule(&k, v, w);
        assert_eq!(ok, k[0] > bound);
    }
}

/// `e_{k+1}` of the SPEC §7 step with limits off, from `e_k`, by the actual step functions.
fn step(r: &Reference, law: &Law, k: &Gains, i: usize, e: [f64; 3]) -> [f64; 3] {
    let steps = crate::analysis::step_gains(law, r).unwrap();
    let k = steps.as_ref().map_or(k, |s| &s[i]);
    let q = pose_from_error(r.pose(i), e);
    let (v, w) = law.command(k, e, r.v[i], r.w[i]);
    tracking_error(arc_step(q, v, w, r.ts), r.pose(i + 1))
}

#[test]
fn step_jacobian_matches_finite_differences() {
    let refs = [
        fig8(),
        Reference::figure_eight(0.1, 30.0, [0.0, 0.0], [1.0, 0.5], 30.0, -1).unwrap(),
        Reference::circle(0.2, 10.0, [0.0, 0.0], 1.0, 7.0, 1).unwrap(),
    ];
    let k = [2.0, 0.4, -0.3, 0.2, 5.0, 5.0];
    for r in &refs {
        for law in &LAWS {
            for i in [0, 3, r.steps() / 3, r.steps() - 1] {
                let j = step_jacobian(r, law, &k, i).unwrap();
                let h = 1e-6;
                for c in 0..3 {
                    let (mut ep, mut em) = ([0.0; 3], [0.0; 3]);
                    ep[c] = h;
                    em[c] = -h;
                    let (p, m) = (step(r, law, &k, i, ep), step(r, law, &k, i, em));
                    for row in 0..3 {
                        let fd = (p[row] - m[row]) / (2.0 * h);
                        assert!(
                            (fd - j[(row, c)]).abs() < 1e-7,
                            "{law:?} step {i} J[{row},{c}] = {} vs fd {fd}",
                            j[(row, c)]
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn sampled_radius_is_the_radius_of_the_plain_product() {
    let r = Reference::figure_eight(0.033, 3.0, [1.1, 0.9], [0.7, 0.7], 30.0, 1).unwrap();
    let mut p = Matrix3::identity();
    for i in 0..r.steps() {
        p = step_jacobian(&r, &Law::Linear, &BOOK, i).unwrap() * p;
    }
    let got = sampled_spectral_radius(&r, &Law::Linear, &BOOK, 0).unwrap();
    assert!((got - spectral_radius(&p)).abs() < 1e-12 * got);
    // Far past k·Ts = 2: ρ ≈ |1 − k11 Ts|^N, near f64's top, reached without overflow.
    let k = [150.0, 0.0, 0.0, 0.0, 5.0, 5.0];
    let long = Reference::figure_eight(0.033, 16.0, [1.1, 0.9], [0.7, 0.7], 30.0, 1).unwrap();
    let rho = sampled_spectral_radius(&long, &Law::Linear, &k, 0).unwrap();
    let per_step = rho.ln() / long.steps() as f64;
    assert!(rho.is_finite() && rho > 1e200, "{rho}");
    assert!(
        (per_step - (150.0f64 * 0.033 - 1.0).ln()).abs() < 0.05,
        "{per_step}"
    );
}

#[test]
fn sampled_boundary_is_near_k_ts_two() {
    let r = fig8();
    let rho = |k11: f64| {
        sampled_spectral_radius(&r, &Law::Linear, &[k11, 0.0, 0.0, 0.0, 5.0, 5.0], 0).unwrap()
    };
    let edge = 2.0 / r.ts;
    assert!(rho(0.99 * edge) < 1.0 && rho(1.01 * edge) > 1.0);
}

#[test]
fn floquet_on_a_circle_is_the_exponential() {
    // Constant feedforward: the monodromy is exp(A_cl P) exactly.
    let c = Reference::circle(0.033, 12.0, [0.0, 0.0], 0.8, 12.0, 1).unwrap();
    let k = [0.3, 0.1, 0.0, 0.0, 0.8, 0.4];
    let m = monodromy(&c, &Law::Linear, &k, 50).unwrap();
    let want = (closed_loop(&k, c.v[0], c.w[0]) * 12.0).exp();
    assert!((m - want).norm() < 1e-12 * want.norm());
    let z = floquet_multipliers(&c, &Law::Linear, &k, FLOQUET_STEPS).unwrap();
    assert!((z[0].norm() - spectral_radius(&want)).abs() < 1e-12);
}

#[test]
fn floquet_converges_with_steps() {
    let r = fig8();
    let k = [0.5, 0.0, 0.0, 0.0, 2.0, 1.0];
    let fine = monodromy(&r, &Law::Linear, &k, 4 * FLOQUET_STEPS).unwrap();
    let ours = monodromy(&r, &Law::Linear, &k, FLOQUET_STEPS).unwrap();
    let rho = spectral_radius(&fine);
    let err = (fine - ours).norm();
    assert!(err < 1e-10 * rho, "{err} vs {rho} {}", fine.norm());
}

#[test]
fn map_agrees_with_the_functions_for_every_law_and_thread_count() {
    let r = Reference::figure_eight(0.033, 30.0, [1.1, 0.9], [0.7, 0.7], 30.0, 1).unwrap();
    let gains = [
        BOOK,
        [10.0, 0.5, 0.0, 0.1, 3.0, 2.0],
        [70.0, 0.0, 0.0, 0.0, 5.0, 5.0],
        [0.5, 0.0, 0.0, 0.0, 2.0, 1.0],
        [30.0, 0.2, 0.1, 0.3, 4.0, 50.0],
    ];
    for law in &LAWS {
        let one = linear_map(&r, law, &gains, 0, Some(1)).unwrap();
        let two = linear_map(&r, law, &gains, 0, Some(2)).unwrap();
        if law.is_stepwise() {
            // No Floquet figure (NaN, so the cells are not `==`): the rest as for the others.
            for (c, (d, k)) in one.iter().zip(two.iter().zip(&gains)) {
                assert!(c.floquet_radius.is_nan() && d.floquet_radius.is_nan());
                assert!(monodromy(&r, law, k, FLOQUET_STEPS).is_err());
                assert_eq!(c.sampled_spectral_radius, d.sampled_spectral_radius);
                assert_eq!(
                    c.sampled_spectral_radius,
                    sampled_spectral_radius(&r, law, k, 0).unwrap()
                );
                assert_eq!(
                    c.frozen_max_real,
                    frozen_poles(&r, law, k).unwrap().worst_real
                );
                assert_eq!(c.paper_ok, paper_criterion(&r, law, k).unwrap().holds());
            }
            continue;
        }
        assert_eq!(one, two);
        for (c, k) in one.iter().zip(&gains) {
            let f = frozen_poles(&r, law, k).unwrap();
            assert_eq!(c.frozen_max_real, f.worst_real);
            assert_eq!(
                c.sampled_spectral_radius,
                sampled_spectral_radius(&r, law, k, 0).unwrap()
            );
            assert_eq!(c.paper_ok, paper_criterion(&r, law, k).unwrap().holds());
            let m = monodromy(&r, law, k, FLOQUET_STEPS).unwrap();
            assert_eq!(c.floquet_radius, spectral_radius(&m));
            let z = floquet_multipliers(&r, law, k, FLOQUET_STEPS).unwrap();
            assert!((c.floquet_radius - z[0].norm()).abs() <= 1e-14 * z[0].norm());
        }
    }
    let line = Reference::line(0.1, 2.0, [0.0, 0.0], 0.0, 0.3, 1).unwrap();
    assert!(linear_map(&line, &Law::Linear, &gains, 0, None).unwrap()[0]
        .floquet_radius
        .is_nan());
}

#[test]
fn absurdly_stiff_gains_give_nan_not_a_hang() {
    let r = fig8();
    let k = [1e6, 0.0, 0.0, 0.0, 5.0, 5.0];
    let z = floquet_multipliers(&r, &Law::Linear, &k, 10).unwrap();
    assert!(z.iter().all(|z| z.re.is_nan() || z.norm().is_finite()));
    let cell = linear_map(&r, &Law::Linear, &[k], 0, Some(1)).unwrap()[0];
    assert!(cell.floquet_radius.is_nan() || cell.floquet_radius.is_finite());
    assert!(spectral_radius(&Matrix3::from_element(f64::NAN)).is_nan());
}

#[test]
fn bad_input_is_named() {
    let line = Reference::line(0.1, 2.0, [0.0, 0.0], 0.0, 0.3, 1).unwrap();
    let e = floquet_multipliers(&line, &Law::Linear, &BOOK, FLOQUET_STEPS).unwrap_err();
    assert!(e.to_string().starts_with("reference"), "{e}");
    let nan = [f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0];
    assert!(frozen_poles(&line, &Law::Linear, &nan)
        .unwrap_err()
        .to_string()
        .starts_with("gains"));
    let bad_law = Law::Scheduled {
        zeta: -1.0,
        g: 85.0,
    };
    assert!(sampled_spectral_radius(&line, &bad_law, &BOOK, 0).is_err());
    assert!(step_jacobian(&line, &Law::Linear, &BOOK, line.steps()).is_err());
    assert!(linear_map(&line, &Law::Linear, &[BOOK], 0, Some(0)).is_err());
}

/// The plain product of the augmented steps, `M_{N−1}···M_0`.
fn dense_product(r: &Reference, law: &Law, k: &Gains, d: usize) -> nalgebra::DMatrix<f64> {
    let n = augmented_dim(d);
    let mut p = nalgebra::DMatrix::identity(n, n);
    for i in 0..r.steps() {
        p = delayed_step_jacobian(r, law, k, i, d).unwrap() * p;
    }
    p
}

#[test]
fn delayed_radius_is_the_radius_of_the_plain_augmented_product() {
    let r = Reference::figure_eight(0.033, 3.0, [1.1, 0.9], [0.7, 0.7], 30.0, 1).unwrap();
    let k = [2.0, 0.4, -0.3, 0.2, 5.0, 5.0];
    for law in &LAWS {
        // d = 0: the 3×3 steps themselves.
        let j0 = delayed_step_jacobian(&r, law, &k, 5, 0).unwrap();
        let j = step_jacobian(&r, law, &k, 5).unwrap();
        assert_eq!(j0.shape(), (3, 3));
        assert!(j0.iter().zip(j.iter()).all(|(a, b)| a == b));
        for d in 1..=4 {
            let p = dense_product(&r, law, &k, d);
            let s = nalgebra::Schur::new(p.clone()).complex_eigenvalues();
            let want = s.iter().fold(0.0f64, |m, z| m.max(z.norm()));
            let got = sampled_spectral_radius(&r, law, &k, d).unwrap();
            assert!(
                (got - want).abs() <= 1e-10 * want,
                "{law:?} d={d}: {got} vs {want}"
            );
        }
    }
    // The augmented step: the error rows read the oldest FIFO slot, the new slot is G e, the rest
    // shifts.
    let m = delayed_step_jacobian(&r, &Law::Linear, &k, 7, 2).unwrap();
    assert_eq!(m.shape(), (7, 7));
    assert_eq!(
        (m[(3, 0)], m[(4, 2)], m[(5, 3)], m[(6, 4)]),
        (2.0, 5.0, 1.0, 1.0)
    );
    assert_eq!(m[(2, 6)], -r.ts);
    assert_eq!(m.view((0, 3), (3, 2)), nalgebra::Matrix3x2::zeros());
}

/// SPEC §9: on a straight line the `e1` channel is `e_{k+1} = e_k − k11·Ts·e_{k−d}`, stable iff
/// `k11·Ts < 2 sin(π / (2(2d + 1)))`: 2, 1, (√5 − 1)/2, 0.445 for d = 0..3. The radius crosses 1
/// there (the `(e2, e3)` channel, decoupled on a line, is stable throughout).
#[test]
fn delay_moves_the_sampled_boundary_to_the_analytic_bound() {
    let r = Reference::line(0.1, 20.0, [0.0, 0.0], 0.3, 0.4, 1).unwrap();
    let rho = |x: f64, d: usize| {
        let k = [x / r.ts, 0.0, 0.0, 0.0, 1.0, 1.0];
        sampled_spectral_radius(&r, &Law::Linear, &k, d).unwrap()
    };
    for (d, want) in [
        (0, 2.0),
        (1, 1.0),
        (2, 0.5 * (5f64.sqrt() - 1.0)),
        (3, 0.445),
    ] {
        let exact = 2.0 * (std::f64::consts::PI / (2.0 * (2 * d + 1) as f64)).sin();
        assert!((exact - want).abs() < 1e-3);
        let (mut lo, mut hi) = (0.5 * exact, 1.5 * exact);
        assert!(rho(lo, d) < 1.0 && rho(hi, d) > 1.0, "d={d}");
        for _ in 0..50 {
            let mid = 0.5 * (lo + hi);
            if rho(mid, d) < 1.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        eprintln!("d={d}: crossing at k11·Ts = {lo:.9} (analytic {exact:.9})");
        assert!((lo - exact).abs() < 1e-6 * exact, "d={d}: {lo} vs {exact}");
    }
}

#[test]
fn delayed_map_agrees_with_the_function_and_bad_delays_are_named() {
    let r = Reference::figure_eight(0.033, 30.0, [1.1, 0.9], [0.7, 0.7], 30.0, 1).unwrap();
    let gains = [
        BOOK,
        [10.0, 0.5, 0.0, 0.1, 3.0, 2.0],
        [40.0, 0.0, 0.0, 0.0, 5.0, 5.0],
    ];
    let plain = linear_map(&r, &Law::Linear, &gains, 0, Some(1)).unwrap();
    for d in [1, 3] {
        let one = linear_map(&r, &Law::Linear, &gains, d, Some(1)).unwrap();
        assert_eq!(
            one,
            linear_map(&r, &Law::Linear, &gains, d, Some(2)).unwrap()
        );
        for ((c, p), k) in one.iter().zip(&plain).zip(&gains) {
            let want = sampled_spectral_radius(&r, &Law::Linear, k, d).unwrap();
            assert_eq!(c.sampled_spectral_radius.to_bits(), want.to_bits());
            assert_eq!(
                (c.frozen_max_real, c.paper_ok, c.floquet_radius),
                (p.frozen_max_real, p.paper_ok, p.floquet_radius)
            );
        }
    }
    // k11·Ts = 1.32: stable without delay, unstable with one step of it.
    assert!(plain[2].sampled_spectral_radius < 1.0);
    assert!(
        linear_map(&r, &Law::Linear, &gains, 1, None).unwrap()[2].sampled_spectral_radius > 1.0
    );
    let line = Reference::line(0.1, 2.0, [0.0, 0.0], 0.0, 0.3, 1).unwrap();
    let n = line.steps();
    for e in [
        sampled_spectral_radius(&line, &Law::Linear, &BOOK, n).unwrap_err(),
        delayed_step_jacobian(&line, &Law::Linear, &BOOK, 0, n + 5).unwrap_err(),
        linear_map(&line, &Law::Linear, &[BOOK], n, None).unwrap_err(),
    ] {
        assert!(
            e.to_string().starts_with("delay_steps: must be < 20"),
            "{e}"
        );
    }
    assert!(sampled_spectral_radius(&line, &Law::Linear, &BOOK, n - 1).is_ok());
}

#[test]
fn dense_radius_converges_on_an_unbalanced_product() {
    // The 7×7 product of the sampled loop with 2 steps of delay on a waypoint path (a TurtleBot3's
    // limits, k11 = 4.35, k22 = 5, k23 = 25.9), on which nalgebra's Schur without balancing did
    // not converge and the map showed NaN. NumPy's eigvals: 1.6643500687105619e44, a complex
    // pair (the next modulus is 2.3e28).
    #[rustfmt::skip]
    let rows = [
        [-2.9647252712342984e27, -8.121397371860478e33, -4.199611799752081e34, 9.560543228903831e25, 2.1181805430967776e33, 1.0507137540275316e26, 2.3094992932758693e33],
        [4.165179778691927e33, 1.7370463931488334e38, 8.979562701090951e38, -1.9723632192888468e32, -1.879042039122298e39, -1.6832867925125482e32, -1.3459096371584974e39],
        [-1.08849076885233e37, 5.5742084385526e42, 2.8825364134977205e43, 5.491955735148877e35, 4.3220821342736947e42, 4.510073158256209e35, 2.4986153265495217e42],
        [-1.156294695841808e28, -5.9094025904339065e34, -3.055785954352158e35, 2.193388841973136e26, 1.0937794866071074e34, 3.592525869521058e26, 1.3640863425076032e34],
        [-1.511600636975703e38, -3.785957292000317e44, -1.957734986872143e45, 5.073253825489599e36, 1.045342540931574e44, 5.422599472786661e36, 1.1175643413802004e44],
        [-5.681952606818386e27, -9.892856597514166e34, -5.115662137307909e35, -2.8358228030906832e26, 1.2197084525534085e34, 4.769953731493877e25, 1.8513381501762117e34],
        [1.9399603956612085e37, -6.549015976167636e44, -3.3865437162083414e45, -4.59042354862949e36, 5.52554166226223e43, -1.9927313758529197e36, 1.0453626938065722e44],
    ];
    let m = DMatrix::from_fn(7, 7, |i, j| rows[i][j]);
    let rho = dense_spectral_radius(&m);
    assert!((rho / 1.6643500687105619e44 - 1.0).abs() < 1e-12, "{rho:e}");
    // Scaled far toward either end of f64's range, the same radius scaled (the scaling is exact).
    for e in [-700, 600] {
        let s = 2f64.powi(e);
        let r = dense_spectral_radius(&(&m * s));
        assert!((r / (rho * s) - 1.0).abs() < 1e-12, "2^{e}: {r:e}");
    }
    assert_eq!(dense_spectral_radius(&DMatrix::zeros(4, 4)), 0.0);
    let mut nan = m.clone();
    nan[(3, 2)] = f64::NAN;
    assert!(dense_spectral_radius(&nan).is_nan());
}
