//! Control laws (SPEC §4, §10): the command `u = (v, w)` from the error and the reference's
//! feedforward.

use crate::math::sinc;
use crate::riccati;
use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};

/// Gains of the linear law, row-major `[k11, k12, k13, k21, k22, k23]`.
pub type Gains = [f64; 6];

/// A named control law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Law {
    /// The paper's law: `u = u_F + K e`, `u_F = (v_r cos e3, w_r)`.
    Linear,
    /// The book's scheduled gains: `k11 = k23 = 2ζ sqrt(w_r² + g v_r²)`, `k22 = g v_r`, the rest 0;
    /// the gains given per rollout are not used.
    Scheduled { zeta: f64, g: f64 },
    /// The nonlinear (Kanayama-type) law: `v = v_r cos e3 + k11 e1`,
    /// `w = w_r + g v_r sinc(e3) e2 + k23 e3`; the other gains are not used.
    Nonlinear { g: f64 },
    /// WPILib's `RamseteController`: `k = 2ζ sqrt(w_r² + b v_r²)`, `v = v_r cos e3 + k e1`,
    /// `w = w_r + k e3 + b v_r sinc(e3) e2` (computed as the nonlinear law's sum, with `g = b`
    /// and `k11 = k23 = k`); the given gains are not used.
    Ramsete { b: f64, zeta: f64 },
    /// WPILib's `LTVUnicycleController` with its gains exact at every sample ([`ltv_gains`]):
    /// `v = v_r + (K e)_1`, `w = w_r + (K e)_2`, no `cos e3`; the given gains are not used.
    Ltv { q: [f64; 3], r: [f64; 2] },
    /// The time-varying LQR of the sampled loop along the reference (see
    /// `crate::analysis::lqr_gains`): the linear law `u = u_F + K_k e` with `K_k` from the
    /// backward Riccati recursion; the given gains are not used.
    Lqr { q: [f64; 3], r: [f64; 2] },
}

impl Law {
    /// The book's constants: `ζ = 0.9`, `g = 85`.
    pub const BOOK_ZETA: f64 = 0.9;
    pub const BOOK_G: f64 = 85.0;
    /// WPILib's RAMSETE defaults, "well-tested".
    pub const RAMSETE_B: f64 = 2.0;
    pub const RAMSETE_ZETA: f64 = 0.7;
    /// WPILib's LTV defaults: the tolerated errors `q` (m, m, rad) and efforts `r` (m/s, rad/s).
    pub const LTV_Q: [f64; 3] = [0.0625, 0.125, 2.0];
    pub const LTV_R: [f64; 2] = [1.0, 2.0];

    pub fn name(&self) -> &'static str {
        match self {
            Law::Linear => "linear",
            Law::Scheduled { .. } => "scheduled",
            Law::Nonlinear { .. } => "nonlinear",
            Law::Ramsete { .. } => "ramsete",
            Law::Ltv { .. } => "ltv",
            Law::Lqr { .. } => "lqr",
        }
    }

    /// Whether the law's gains are given per step ([`Law::Ltv`], [`Law::Lqr`]): then `k` in
    /// [`Law::command`] and [`Law::gain_at_zero`] is the step's gain.
    pub fn is_stepwise(&self) -> bool {
        matches!(self, Law::Ltv { .. } | Law::Lqr { .. })
    }

    /// The command `(v, w)` before any limit; for a stepwise law `k` is the step's gain.
    #[inline]
    pub fn command(&self, k: &Gains, e: [f64; 3], v_r: f64, w_r: f64) -> (f64, f64) {
        let v_f = v_r * e[2].cos();
        match *self {
            Law::Linear => (
                v_f + k[0] * e[0] + k[1] * e[1] + k[2] * e[2],
                w_r + k[3] * e[0] + k[4] * e[1] + k[5] * e[2],
            ),
            Law::Scheduled { zeta, g } => {
                let k1 = 2.0 * zeta * (w_r * w_r + g * v_r * v_r).sqrt();
                (v_f + k1 * e[0], w_r + g * v_r * e[1] + k1 * e[2])
            }
            Law::Nonlinear { g } => (
                v_f + k[0] * e[0],
                w_r + g * v_r * sinc(e[2]) * e[1] + k[5] * e[2],
            ),
            Law::Ramsete { b, zeta } => {
                let k1 = 2.0 * zeta * (w_r * w_r + b * v_r * v_r).sqrt();
                (
                    v_f + k1 * e[0],
                    w_r + b * v_r * sinc(e[2]) * e[1] + k1 * e[2],
                )
            }
            Law::Ltv { .. } => (
                v_r + (k[0] * e[0] + k[1] * e[1] + k[2] * e[2]),
                w_r + (k[3] * e[0] + k[4] * e[1] + k[5] * e[2]),
            ),
            Law::Lqr { .. } => (
                v_f + k[0] * e[0] + k[1] * e[1] + k[2] * e[2],
                w_r + k[3] * e[0] + k[4] * e[1] + k[5] * e[2],
            ),
        }
    }

    /// The feedback gain the law acts with at zero error: `∂u/∂e` at `e = 0`, a 2×3 row-major
    /// matrix. For the linear law it is `K` itself, for a stepwise law the step's gain `k`.
    pub fn gain_at_zero(&self, k: &Gains, v_r: f64, w_r: f64) -> Gains {
        match *self {
            Law::Linear | Law::Ltv { .. } | Law::Lqr { .. } => *k,
            Law::Scheduled { zeta, g } => {
                let k1 = 2.0 * zeta * (w_r * w_r + g * v_r * v_r).sqrt();
                [k1, 0.0, 0.0, 0.0, g * v_r, k1]
            }
            Law::Nonlinear { g } => [k[0], 0.0, 0.0, 0.0, g * v_r, k[5]],
            Law::Ramsete { b, zeta } => {
                let k1 = 2.0 * zeta * (w_r * w_r + b * v_r * v_r).sqrt();
                [k1, 0.0, 0.0, 0.0, b * v_r, k1]
            }
        }
    }

    /// Whether the law reads the per-rollout gains.
    pub fn uses_gains(&self) -> bool {
        matches!(self, Law::Linear | Law::Nonlinear { .. })
    }
}

/// The LTV law's gain at reference speed `v_r` (SPEC §10): the LQR of the unicycle linearised in
/// the robot's frame (`A = [[0,0,0],[0,0,v],[0,0,0]]`, `v = v_r` but `1e-4` where
/// `|v_r| < 1e-4`, as WPILib keeps the Riccati equation well posed; `B = [[1,0],[0,0],[0,1]]`),
/// discretised by a zero-order hold over `ts` (exact: `A` is nilpotent, so
/// `A_d = I + A ts`, `B_d = B ts + A B ts²/2`), with Bryson's `Q = diag(1/q²)`,
/// `R = diag(1/r²)` (an infinite `q` weighs nothing). `K = (B_dᵀSB_d + R)⁻¹B_dᵀSA_d`, row-major,
/// acting as `u = u_r + K e`. With diagonal weights the problem splits exactly: the along-track
/// error and the speed (`e1⁺ = e1 + ts·v`: a scalar equation, solved in closed form), and the
/// sideways and heading errors with the turn rate (a 2-state equation); the cross gains are 0.
/// `None` if the Riccati equation has no solution (not for validated `q`, `r`).
pub fn ltv_gains(v_r: f64, ts: f64, q: &[f64; 3], r: &[f64; 2]) -> Option<Gains> {
    let v = if v_r.abs() < 1e-4 { 1e-4 } else { v_r };
    let inv2 = |x: f64| 1.0 / (x * x);
    // The scalar equation `b²s² = q b² s + q r` (b = ts), its positive root.
    let (q1, r1, b2) = (inv2(q[0]), inv2(r[0]), ts * ts);
    let s1 = (q1 * b2 + (q1 * q1 * b2 * b2 + 4.0 * b2 * q1 * r1).sqrt()) / (2.0 * b2);
    let k11 = ts * s1 / (b2 * s1 + r1);
    let a = Matrix2::new(1.0, v * ts, 0.0, 1.0);
    let b = Vector2::new(0.5 * v * ts * ts, ts);
    let q2 = Matrix2::from_diagonal(&Vector2::new(inv2(q[1]), inv2(q[2])));
    let r2 = inv2(r[1]);
    let s = riccati::dare2(&a, &b, &q2, r2)?;
    let bts = b.transpose() * s;
    let k = bts * a / ((bts * b)[0] + r2);
    let out = [k11, 0.0, 0.0, 0.0, k[0], k[1]];
    out.iter().all(|x| x.is_finite()).then_some(out)
}

/// Bryson's rule: `Q = diag(1/q²)`, `R = diag(1/r²)`.
pub fn bryson(q: &[f64; 3], r: &[f64; 2]) -> (Matrix3<f64>, Matrix2<f64>) {
    let inv2 = |x: f64| 1.0 / (x * x);
    (
        Matrix3::from_diagonal(&Vector3::new(inv2(q[0]), inv2(q[1]), inv2(q[2]))),
        Matrix2::from_diagonal(&Vector2::new(inv2(r[0]), inv2(r[1]))),
    )
}

/// One of every law, with the book's and WPILib's constants: what the tests run each law with.
#[cfg(test)]
pub(crate) const EVERY_LAW: [Law; 6] = [
    Law::Linear,
    Law::Scheduled {
        zeta: Law::BOOK_ZETA,
        g: Law::BOOK_G,
    },
    Law::Nonlinear { g: Law::BOOK_G },
    Law::Ramsete {
        b: Law::RAMSETE_B,
        zeta: Law::RAMSETE_ZETA,
    },
    Law::Ltv {
        q: Law::LTV_Q,
        r: Law::LTV_R,
    },
    Law::Lqr {
        q: Law::LTV_Q,
        r: Law::LTV_R,
    },
];

#[cfg(test)]
mod tests {
    use super::*;

    /// WPILib's table of LTV gains (`peers-wpilib.md` §1.3, defaults, `dt = 0.02`).
    #[test]
    fn ltv_gains_match_wpilib_table() {
        for (v, k22, k23) in [
            (0.5, 15.35, 4.03),
            (1.0, 15.11, 5.58),
            (2.0, 14.76, 7.74),
            (4.0, 14.28, 10.73),
            (9.0, 13.50, 15.61),
        ] {
            let k = ltv_gains(v, 0.02, &Law::LTV_Q, &Law::LTV_R).unwrap();
            assert!((k[0] - 13.6435).abs() < 1e-4, "{v}: {k:?}");
            assert!(
                (k[4] - k22).abs() < 6e-3 && (k[5] - k23).abs() < 6e-3,
                "{v}: {k:?}"
            );
            for i in [1, 2, 3] {
                assert!(k[i].abs() < 1e-9, "{v}: {k:?}");
            }
        }
        // The split problem is the full one.
        for v in [1e-5f64, 0.3, -2.0, 9.0] {
            let ts = 0.033;
            let vv = if v.abs() < 1e-4 { 1e-4 } else { v };
            let a = Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, vv * ts, 0.0, 0.0, 1.0);
            let b = nalgebra::Matrix3x2::new(ts, 0.0, 0.0, 0.5 * vv * ts * ts, 0.0, ts);
            let (qm, rm) = bryson(&Law::LTV_Q, &Law::LTV_R);
            let s = riccati::dare(&a, &b, &qm, &rm).unwrap();
            let full = riccati::gain(&a, &b, &rm, &s).unwrap();
            let split = ltv_gains(v, ts, &Law::LTV_Q, &Law::LTV_R).unwrap();
            for (i, x) in split.iter().enumerate() {
                let want = full[(i / 3, i % 3)];
                assert!(
                    (x - want).abs() <= 1e-11 * (1.0 + want.abs()),
                    "{v} {i}: {x} vs {want}"
                );
            }
        }
        // Reversing flips k22 only.
        let (f, r) = (
            ltv_gains(1.0, 0.02, &Law::LTV_Q, &Law::LTV_R).unwrap(),
            ltv_gains(-1.0, 0.02, &Law::LTV_Q, &Law::LTV_R).unwrap(),
        );
        assert!((f[4] + r[4]).abs() < 1e-9 && (f[5] - r[5]).abs() < 1e-9);
    }

    #[test]
    fn feedforward_alone_at_zero_error() {
        let k = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        for law in EVERY_LAW {
            assert_eq!(law.command(&k, [0.0; 3], 0.3, 0.7), (0.3, 0.7));
        }
    }

    #[test]
    fn gain_at_zero_is_the_derivative() {
        let k = [1.5, -0.5, 0.25, 0.1, 4.0, 3.0];
        let (vr, wr) = (0.3, -0.8);
        for law in EVERY_LAW {
            let j = law.gain_at_zero(&k, vr, wr);
            let h = 1e-7;
            for i in 0..3 {
                let mut ep = [0.0; 3];
                let mut em = [0.0; 3];
                ep[i] = h;
                em[i] = -h;
                let (vp, wp) = law.command(&k, ep, vr, wr);
                let (vm, wm) = law.command(&k, em, vr, wr);
                assert!(
                    ((vp - vm) / (2.0 * h) - j[i]).abs() < 1e-6,
                    "{law:?} v/e{i}"
                );
                assert!(
                    ((wp - wm) / (2.0 * h) - j[3 + i]).abs() < 1e-6,
                    "{law:?} w/e{i}"
                );
            }
        }
    }
}
