//! The sampled loop of SPEC §7 linearised: per-step Jacobians of the error at zero error (limits
//! off) and the spectral radius of their product over the run.

use super::check;
use super::eigen::spectral_radius;
use super::lanes::{gain_at_zero_lanes, gain_lanes, identity, mul, LANES};
use crate::control::{Gains, Law};
use crate::error::{invalid, Result};
use crate::math::{sinc, sinc_prime};
use crate::reference::Reference;
use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};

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
        }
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
    let t = StepTerms::new(reference, step);
    Ok(t.jacobian(&law.gain_at_zero(k, t.v_r, t.w_r)))
}

pub(super) fn all_step_terms(reference: &Reference) -> Vec<StepTerms> {
    (0..reference.steps())
        .map(|k| StepTerms::new(reference, k))
        .collect()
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
        let g = gain_at_zero_lanes(law, k, &rows, t.v_r, t.w_r);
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
/// (< 1 stable, > 1 unstable).
pub fn sampled_spectral_radius(reference: &Reference, law: &Law, k: &Gains) -> Result<f64> {
    check(law, k)?;
    let [rho] = sampled_lanes(&all_step_terms(reference), law, &[*k]);
    Ok(rho)
}

dispatch!(pub(super) sampled_kernel, avx512: true, (
    terms: &[StepTerms],
    law: &Law,
    k: &[Gains; LANES]
) -> [f64; LANES] = sampled_lanes(terms, law, k));
