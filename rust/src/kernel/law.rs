//! The control laws of [`crate::control::Law`] for the lane kernel: the same expressions in the
//! same order on [`Vector`]s, one type per law so that each lane loop is
//! compiled for one law with no branch inside.

use super::simd::Vector;
use super::trig::{sin_cos, sinc};
use crate::control::Gains;

/// The reference's feedforward at one step and what a law derives from it once per step.
#[derive(Clone, Copy)]
pub(super) struct Feed {
    pub v_r: f64,
    pub w_r: f64,
    /// `g·v_r` (scheduled and nonlinear laws).
    pub gv: f64,
    /// The scheduled `k11 = k23 = 2ζ sqrt(w_r² + g v_r²)`.
    pub k1: f64,
    /// The step's gain of a stepwise law.
    pub k: Gains,
}

pub(super) trait LaneLaw: Copy {
    /// At step `kk` of the reference.
    fn feed(&self, kk: usize, v_r: f64, w_r: f64) -> Feed;
    /// `(v, w)` before any limit, as [`crate::control::Law::command`]; `cos_e3` is `cos e3`.
    fn command<V: Vector>(&self, k: &[V; 6], e: [V; 3], cos_e3: V, f: &Feed) -> (V, V);
}

#[derive(Clone, Copy)]
pub(super) struct Linear;

#[derive(Clone, Copy)]
pub(super) struct Scheduled {
    pub zeta: f64,
    pub g: f64,
}

/// The nonlinear law, and RAMSETE: the same expression with `k11 = k23` scheduled as the
/// book's `k1` when `ramsete_zeta` is given (a branch uniform over lanes and steps).
#[derive(Clone, Copy)]
pub(super) struct Nonlinear {
    pub g: f64,
    pub ramsete_zeta: Option<f64>,
}

/// A law whose gain is given per step (LTV, LQR), the same for every lane: `u = u_F + K_k e`
/// with `u_F = (v_r cos e3, w_r)`, or `(v_r, w_r)` when `!cos_ff` (WPILib's LTV).
#[derive(Clone, Copy)]
pub(super) struct Stepwise<'a> {
    pub gains: &'a [Gains],
    pub cos_ff: bool,
}

impl LaneLaw for Linear {
    #[inline(always)]
    fn feed(&self, _: usize, v_r: f64, w_r: f64) -> Feed {
        Feed {
            v_r,
            w_r,
            gv: 0.0,
            k1: 0.0,
            k: [0.0; 6],
        }
    }

    #[inline(always)]
    fn command<V: Vector>(&self, k: &[V; 6], e: [V; 3], cos_e3: V, f: &Feed) -> (V, V) {
        let v_f = V::splat(f.v_r) * cos_e3;
        (
            v_f + k[0] * e[0] + k[1] * e[1] + k[2] * e[2],
            V::splat(f.w_r) + k[3] * e[0] + k[4] * e[1] + k[5] * e[2],
        )
    }
}

impl LaneLaw for Scheduled {
    #[inline(always)]
    fn feed(&self, _: usize, v_r: f64, w_r: f64) -> Feed {
        let (zeta, g) = (self.zeta, self.g);
        Feed {
            v_r,
            w_r,
            gv: g * v_r,
            k1: 2.0 * zeta * (w_r * w_r + g * v_r * v_r).sqrt(),
            k: [0.0; 6],
        }
    }

    #[inline(always)]
    fn command<V: Vector>(&self, _: &[V; 6], e: [V; 3], cos_e3: V, f: &Feed) -> (V, V) {
        let v_f = V::splat(f.v_r) * cos_e3;
        let k1 = V::splat(f.k1);
        (
            v_f + k1 * e[0],
            V::splat(f.w_r) + V::splat(f.gv) * e[1] + k1 * e[2],
        )
    }
}

impl LaneLaw for Nonlinear {
    #[inline(always)]
    fn feed(&self, _: usize, v_r: f64, w_r: f64) -> Feed {
        let g = self.g;
        Feed {
            v_r,
            w_r,
            gv: g * v_r,
            k1: self
                .ramsete_zeta
                .map_or(0.0, |zeta| 2.0 * zeta * (w_r * w_r + g * v_r * v_r).sqrt()),
            k: [0.0; 6],
        }
    }

    #[inline(always)]
    /// `sin e3` is evaluated here (its quotient by a small `e3` needs it relatively accurate),
    /// and `cos e3` with it.
    fn command<V: Vector>(&self, k: &[V; 6], e: [V; 3], _: V, f: &Feed) -> (V, V) {
        let (sin_e3, cos_e3) = sin_cos(e[2]);
        let v_f = V::splat(f.v_r) * cos_e3;
        let (k11, k23) = if self.ramsete_zeta.is_some() {
            (V::splat(f.k1), V::splat(f.k1))
        } else {
            (k[0], k[5])
        };
        (
            v_f + k11 * e[0],
            V::splat(f.w_r) + V::splat(f.gv) * sinc(e[2], sin_e3) * e[1] + k23 * e[2],
        )
    }
}

impl LaneLaw for Stepwise<'_> {
    #[inline(always)]
    fn feed(&self, kk: usize, v_r: f64, w_r: f64) -> Feed {
        Feed {
            v_r,
            w_r,
            gv: 0.0,
            k1: 0.0,
            k: self.gains[kk],
        }
    }

    #[inline(always)]
    fn command<V: Vector>(&self, _: &[V; 6], e: [V; 3], cos_e3: V, f: &Feed) -> (V, V) {
        let k = f.k.map(V::splat);
        if self.cos_ff {
            // The linear law's sum, in its order.
            Linear.command(&k, e, cos_e3, f)
        } else {
            // WPILib's order: the feedback first, then the reference added.
            (
                V::splat(f.v_r) + (k[0] * e[0] + k[1] * e[1] + k[2] * e[2]),
                V::splat(f.w_r) + (k[3] * e[0] + k[4] * e[1] + k[5] * e[2]),
            )
        }
    }
}
