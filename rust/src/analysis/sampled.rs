//! The sampled loop of SPEC §7 linearised: per-step Jacobians of the error at zero error (limits
//! off) and the spectral radius of their product over the run.

use super::check;
use super::eigen::{dense_spectral_radius, spectral_radius};
use super::gains::step_gains;
use super::lanes::{gain_at_zero_lanes, gain_lanes, identity, mul, LANES};
use crate::control::{Gains, Law};
use crate::error::{invalid, Result};
use crate::math::{sinc, sinc_prime};
use crate::reference::Reference;
use nalgebra::{DMatrix, Matrix2, Matrix3, Matrix3x2, Vector2, Vector3};
use std::collections::VecDeque;

/// `R(θ)` of SPEC §3 restricted to the plane, and its derivative.
pub(super) fn rot(theta: f64) -> (Matrix2<f64>, Matrix2<f64>) {
    let (s, c) = theta.sin_cos();
    (Matrix2::new(c, s, -s, c), Matrix2::new(-s, c, -c, -s))
}

/// The Jacobian of one SPEC §7 step (limits off) at zero error, split by what depends on the
/// gains: `J = base + a G_vᵀ + b G_wᵀ`, with `G = ∂u/∂e` the law's gain at zero error.
#[derive(Clone, Copy, Debug)]
pub(super) struct StepTerms {
    base: Matrix3<f64>,
    a: Vector3<f64>,
    b: Vector3<f64>,
    v_r: f64,
    w_r: f64,
    /// A stepwise law's gain at this step.
    step: Option<Gains>,
}

impl StepTerms {
    /// Step `k → k+1` of `reference`. The chain: `q(e)` by `pose_from_error` (`θ = θ_r − e3`,
    /// `p = p_r − R(θ)ᵀ e12`), `u(e)` by the law, the arc `θ' = θ + wTs`, `φ = θ + wTs/2`,
    /// `s = vTs sinc(wTs/2)`, `p' = p + s(cos φ, sin φ)`, then `e'12 = R(θ')(p_r' − p')`,
    /// `e'3 = θ_r' − θ'`. The nominal arc from the reference pose with `(v_r, w_r)` misses sample
    /// `k+1` by `d = p_r' − p'`, so `∂e'12/∂θ'` keeps the term `R'(θ')d`.
    fn new(reference: &Reference, k: usize) -> Self {
        let ts = reference.ts;
        let (v, w, th) = (reference.v[k], reference.w[k], reference.theta[k]);
        let half = 0.5 * w * ts;
        let s0 = v * ts * sinc(half);
        let phi = th + half;
        let (sp, cp) = phi.sin_cos();
        let (c_phi, n_phi) = (Vector2::new(cp, sp), Vector2::new(-sp, cp));
        let d = Vector2::new(reference.x[k + 1], reference.y[k + 1])
            - (Vector2::new(reference.x[k], reference.y[k]) + s0 * c_phi);
        let (r0, _) = rot(th);
        let (r1, dr1) = rot(th + w * ts);
        // ∂s/∂e = α G_v + β G_w.
        let alpha = ts * sinc(half);
        let beta = v * ts * sinc_prime(half) * 0.5 * ts;

        let mut base = Matrix3::zeros();
        base.fixed_view_mut::<2, 2>(0, 0)
            .copy_from(&(r1 * r0.transpose()));
        base.fixed_view_mut::<2, 1>(0, 2)
            .copy_from(&(r1 * (s0 * n_phi) - dr1 * d));
        base[(2, 2)] = 1.0;
        let a2 = -alpha * (r1 * c_phi);
        let b2 = -(r1 * (beta * c_phi + 0.5 * ts * s0 * n_phi)) + ts * (dr1 * d);
        Self {
            base,
            a: Vector3::new(a2[0], a2[1], 0.0),
            b: Vector3::new(b2[0], b2[1], -ts),
            v_r: v,
            w_r: w,
            step: None,
        }
    }

    /// The law's gain at zero error at this step.
    fn gain(&self, law: &Law, k: &Gains) -> Gains {
        law.gain_at_zero(self.step.as_ref().unwrap_or(k), self.v_r, self.w_r)
    }

    /// The open loop `e_{k+1} ≈ A e_k + B u_B` (feedforward on, `u_B` the feedback).
    fn open_loop(&self) -> (Matrix3<f64>, Matrix3x2<f64>) {
        let mut b = Matrix3x2::zeros();
        b.set_column(0, &self.a);
        b.set_column(1, &self.b);
        (self.base, b)
    }

    #[inline]
    fn jacobian(&self, g: &Gains) -> Matrix3<f64> {
        let gv = nalgebra::RowVector3::new(g[0], g[1], g[2]);
        let gw = nalgebra::RowVector3::new(g[3], g[4], g[5]);
        self.base + self.a * gv + self.b * gw
    }
}

/// `∂e_{k+1}/∂e_k` at `e_k = 0` of the SPEC §7 step with limits off.
pub fn step_jacobian(
    reference: &Reference,
    law: &Law,
    k: &Gains,
    step: usize,
) -> Result<Matrix3<f64>> {
    check(law, k)?;
    if step >= reference.steps() {
        return Err(invalid(
            "step",
            format!(
                "must be < {} (the number of steps), got {step}",
                reference.steps()
            ),
        ));
    }
    let t = step_terms(reference, law, step)?;
    Ok(t.jacobian(&t.gain(law, k)))
}

/// The open-loop step `k → k+1` at zero error (limits off): `(A_k, B_k)` with
/// `e_{k+1} ≈ A_k e_k + B_k u_B` for the feedback `u_B` added to the feedforward
/// `(v_r cos e3, w_r)`; the closed loop of a gain `G` is [`step_jacobian`]'s `A_k + B_k G`.
/// `step` must be below the reference's steps.
pub fn open_loop_step(reference: &Reference, step: usize) -> (Matrix3<f64>, Matrix3x2<f64>) {
    StepTerms::new(reference, step).open_loop()
}

/// Every step's terms, with a stepwise law's gains.
pub(super) fn all_step_terms(reference: &Reference, law: &Law) -> Result<Vec<StepTerms>> {
    let steps = step_gains(law, reference)?;
    Ok((0..reference.steps())
        .map(|k| StepTerms {
            step: steps.as_ref().map(|s| s[k]),
            ..StepTerms::new(reference, k)
        })
        .collect())
}

/// One step's terms, with a stepwise law's gain.
fn step_terms(reference: &Reference, law: &Law, step: usize) -> Result<StepTerms> {
    let steps = step_gains(law, reference)?;
    Ok(StepTerms {
        step: steps.map(|s| s[step]),
        ..StepTerms::new(reference, step)
    })
}

/// Spectral radii of `J_{N−1}···J_0` for `L` gain rows. The running product is rescaled by
/// powers of two whenever it leaves `[2^-400, 2^400]` (exact, no rounding), the exponent kept
/// apart, so it neither overflows nor underflows; a result is `inf` or 0 only beyond `f64`'s
/// range.
#[inline(always)]
pub(super) fn sampled_lanes<const L: usize>(
    terms: &[StepTerms],
    law: &Law,
    k: &[Gains; L],
) -> [f64; L] {
    const BIG: f64 = 2.582249878086908e120; // 2^400
    let mut p = identity::<L>();
    let mut exp2 = [0i32; L];
    let rows = gain_lanes(law, k);
    for t in terms {
        let g = gain_at_zero_lanes(law, k, &rows, t.step.as_ref(), t.v_r, t.w_r);
        let mut j = [[0.0; L]; 9];
        for (i, row) in j.iter_mut().enumerate() {
            let (r, c) = (i / 3, i % 3);
            let (base, a, b) = (t.base[(r, c)], t.a[r], t.b[r]);
            for l in 0..L {
                row[l] = base + a * g[c][l] + b * g[3 + c][l];
            }
        }
        p = mul(&j, &p);
        // The largest modulus of each lane (`f64::max` without its NaN rule, which is moot from
        // 0: a NaN entry never wins either way).
        let mut m = [0.0f64; L];
        for row in &p {
            for l in 0..L {
                let x = row[l].abs();
                m[l] = if x > m[l] { x } else { m[l] };
            }
        }
        // A zero product stays zero; a non-finite one ends as NaN.
        let rescale = |m: f64| m.is_finite() && m > 0.0 && !(1.0 / BIG..=BIG).contains(&m);
        let mut any = false;
        for &m in &m {
            any |= (m > BIG) & (m <= f64::MAX) | (m < 1.0 / BIG) & (m > 0.0);
        }
        if any {
            for l in 0..L {
                if rescale(m[l]) {
                    let e = m[l].log2().round() as i32;
                    for row in p.iter_mut() {
                        row[l] *= 2f64.powi(-e);
                    }
                    exp2[l] += e;
                }
            }
        }
    }
    std::array::from_fn(|l| {
        let m = Matrix3::from_fn(|i, j| p[3 * i + j][l]);
        if m.iter().all(|x| x.is_finite()) {
            spectral_radius(&m) * 2f64.powi(exp2[l])
        } else {
            f64::NAN
        }
    })
}

/// The spectral radius of the product of the per-step Jacobians over the whole reference: for a
/// periodic reference sampled over one period, the exact linear verdict on the sampled loop
/// (< 1 stable, > 1 unstable). With `delay_steps = d > 0` the product is that of the augmented
/// steps of [`delayed_step_jacobian`] (`d < N`).
pub fn sampled_spectral_radius(
    reference: &Reference,
    law: &Law,
    k: &Gains,
    delay_steps: usize,
) -> Result<f64> {
    check(law, k)?;
    check_delay(reference, delay_steps)?;
    let terms = all_step_terms(reference, law)?;
    if delay_steps > 0 {
        return Ok(delayed_radius(&terms, law, k, delay_steps));
    }
    let [rho] = sampled_lanes(&terms, law, &[*k]);
    Ok(rho)
}

dispatch!(pub(super) sampled_kernel, avx512: true, (
    terms: &[StepTerms],
    law: &Law,
    k: &[Gains; LANES]
) -> [f64; LANES] = sampled_lanes(terms, law, k));

/// Dimension `3 + 2d` of the sampled loop's state under `d` steps of actuation delay: the error
/// and the FIFO of the last `d` command deviations `δu = (δv, δw)`.
pub fn augmented_dim(delay_steps: usize) -> usize {
    3 + 2 * delay_steps
}

/// Checks a delay against the reference: `0 ≤ d < N`.
pub(super) fn check_delay(reference: &Reference, delay_steps: usize) -> Result<()> {
    if delay_steps >= reference.steps() {
        return Err(invalid(
            "delay_steps",
            format!(
                "must be < {} (the reference's steps), got {delay_steps}",
                reference.steps()
            ),
        ));
    }
    Ok(())
}

/// The step `k → k+1` of the sampled loop under `d` steps of actuation delay (SPEC §9.4, limits
/// off), linearised at zero error: `x_{k+1} = M_k x_k` with `x_k = (e_k, δu_{k−1}, …, δu_{k−d})`,
///
/// - `e_{k+1} = base_k e_k + a_k δv_{k−d} + b_k δw_{k−d}` (the robot drives the command computed
///   `d` steps earlier),
/// - `δu_k = G_k e_k` (`G_k` the law's gain at zero error at sample `k`) enters the FIFO,
/// - the rest of the FIFO moves one place.
///
/// The feedforward is taken as driven on time: its own delay is a forcing term of the error, not
/// a matter of its stability. With `d = 0` this is [`step_jacobian`].
pub fn delayed_step_jacobian(
    reference: &Reference,
    law: &Law,
    k: &Gains,
    step: usize,
    delay_steps: usize,
) -> Result<DMatrix<f64>> {
    let j = step_jacobian(reference, law, k, step)?;
    check_delay(reference, delay_steps)?;
    let d = delay_steps;
    if d == 0 {
        return Ok(DMatrix::from_fn(3, 3, |r, c| j[(r, c)]));
    }
    let t = step_terms(reference, law, step)?;
    let g = t.gain(law, k);
    let n = augmented_dim(d);
    let mut m = DMatrix::zeros(n, n);
    let old = 3 + 2 * (d - 1);
    for r in 0..3 {
        for c in 0..3 {
            m[(r, c)] = t.base[(r, c)];
            m[(3, c)] = g[c];
            m[(4, c)] = g[3 + c];
        }
        m[(r, old)] = t.a[r];
        m[(r, old + 1)] = t.b[r];
    }
    for i in 5..n {
        m[(i, i - 2)] = 1.0;
    }
    Ok(m)
}

/// Rows of the running product `M_{k−1}···M_0` for one state component, with their largest
/// modulus.
#[derive(Clone)]
struct Row {
    x: Vec<f64>,
    max: f64,
}

impl Row {
    fn unit(n: usize, i: usize) -> Self {
        let mut x = vec![0.0; n];
        x[i] = 1.0;
        Self { x, max: 1.0 }
    }

    fn set_max(&mut self) {
        // `f64::max` without its NaN rule, as in the lanes.
        self.max = self
            .x
            .iter()
            .fold(0.0f64, |m, &v| if v.abs() > m { v.abs() } else { m });
    }
}

/// The spectral radius of `M_{N−1}···M_0` ([`delayed_step_jacobian`]) for one gain row, `d ≥ 1`.
/// The product is kept by rows, the FIFO's rows in a ring, so that a step costs `O(3 + 2d)` per
/// row it writes (the shift moves no numbers); rescaled by exact powers of two as
/// [`sampled_lanes`] does.
pub(super) fn delayed_radius(terms: &[StepTerms], law: &Law, k: &Gains, d: usize) -> f64 {
    const BIG: f64 = 2.582249878086908e120; // 2^400
    let n = augmented_dim(d);
    let mut e: [Row; 3] = std::array::from_fn(|i| Row::unit(n, i));
    // Newest first: slot s holds δu_{k−1−s}.
    let mut fifo: VecDeque<[Row; 2]> = (0..d)
        .map(|s| [Row::unit(n, 3 + 2 * s), Row::unit(n, 4 + 2 * s)])
        .collect();
    let mut next: [Row; 3] = std::array::from_fn(|_| Row {
        x: vec![0.0; n],
        max: 0.0,
    });
    let mut exp2 = 0i32;
    for t in terms {
        let g = t.gain(law, k);
        let Some(mut oldest) = fifo.pop_back() else {
            return f64::NAN; // d = 0 is sampled_lanes' case
        };
        for (r, out) in next.iter_mut().enumerate() {
            let (b0, b1, b2) = (t.base[(r, 0)], t.base[(r, 1)], t.base[(r, 2)]);
            let (a, b) = (t.a[r], t.b[r]);
            for c in 0..n {
                out.x[c] = b0 * e[0].x[c]
                    + b1 * e[1].x[c]
                    + b2 * e[2].x[c]
                    + a * oldest[0].x[c]
                    + b * oldest[1].x[c];
            }
            out.set_max();
        }
        // The oldest slot's storage takes the newest command deviation, from the old error.
        for (i, out) in oldest.iter_mut().enumerate() {
            let (g0, g1, g2) = (g[3 * i], g[3 * i + 1], g[3 * i + 2]);
            for c in 0..n {
                out.x[c] = g0 * e[0].x[c] + g1 * e[1].x[c] + g2 * e[2].x[c];
            }
            out.set_max();
        }
        fifo.push_front(oldest);
        std::mem::swap(&mut e, &mut next);
        let m =
            e.iter()
                .chain(fifo.iter().flatten())
                .fold(0.0f64, |m, r| if r.max > m { r.max } else { m });
        if m.is_finite() && m > 0.0 && !(1.0 / BIG..=BIG).contains(&m) {
            let s = m.log2().round() as i32;
            let f = 2f64.powi(-s);
            for r in e.iter_mut().chain(fifo.iter_mut().flatten()) {
                r.x.iter_mut().for_each(|x| *x *= f);
                r.max *= f;
            }
            exp2 += s;
        }
    }
    let rows: Vec<&Row> = e.iter().chain(fifo.iter().flatten()).collect();
    let p = DMatrix::from_fn(n, n, |i, j| rows[i].x[j]);
    dense_spectral_radius(&p) * 2f64.powi(exp2)
}
