//! Control laws (SPEC §4): the command `u = (v, w)` from the error and the reference's feedforward.

use crate::math::sinc;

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
}

impl Law {
    /// The book's constants: `ζ = 0.9`, `g = 85`.
    pub const BOOK_ZETA: f64 = 0.9;
    pub const BOOK_G: f64 = 85.0;

    pub fn name(&self) -> &'static str {
        match self {
            Law::Linear => "linear",
            Law::Scheduled { .. } => "scheduled",
            Law::Nonlinear { .. } => "nonlinear",
        }
    }

    /// The command `(v, w)` before any limit.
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
        }
    }

    /// The feedback gain the law acts with at zero error: `∂u/∂e` at `e = 0`, a 2×3 row-major
    /// matrix. For the linear law it is `K` itself.
    pub fn gain_at_zero(&self, k: &Gains, v_r: f64, w_r: f64) -> Gains {
        match *self {
            Law::Linear => *k,
            Law::Scheduled { zeta, g } => {
                let k1 = 2.0 * zeta * (w_r * w_r + g * v_r * v_r).sqrt();
                [k1, 0.0, 0.0, 0.0, g * v_r, k1]
            }
            Law::Nonlinear { g } => [k[0], 0.0, 0.0, 0.0, g * v_r, k[5]],
        }
    }

    /// Whether the law reads the per-rollout gains.
    pub fn uses_gains(&self) -> bool {
        !matches!(self, Law::Scheduled { .. })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn feedforward_alone_at_zero_error() {
        let k = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        for law in [
            Law::Linear,
            Law::Scheduled { zeta: 0.9, g: 85.0 },
            Law::Nonlinear { g: 85.0 },
        ] {
            assert_eq!(law.command(&k, [0.0; 3], 0.3, 0.7), (0.3, 0.7));
        }
    }

    #[test]
    fn gain_at_zero_is_the_derivative() {
        let k = [1.5, -0.5, 0.25, 0.1, 4.0, 3.0];
        let (vr, wr) = (0.3, -0.8);
        for law in [
            Law::Linear,
            Law::Scheduled { zeta: 0.9, g: 85.0 },
            Law::Nonlinear { g: 85.0 },
        ] {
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
