//! The control laws of [`crate::control::Law`] for the lane kernel: the same expressions in the
//! same order on [`Vector`]s, one type per law so that each lane loop is
//! compiled for one law with no branch inside.

use super::simd::Vector;
use super::trig::{sin_cos, sinc};

/// The reference's feedforward at one step and what a law derives from it once per step.
#[derive(Clone, Copy)]
pub(super) struct Feed {
    pub v_r: f64,
    pub w_r: f64,
    /// `g·v_r` (scheduled and nonlinear laws).
    pub gv: f64,
    /// The scheduled `k11 = k23 = 2ζ sqrt(w_r² + g v_r²)`.
    pub k1: f64,
}

pub(super) trait LaneLaw: Copy {
    fn feed(&self, v_r: f64, w_r: f64) -> Feed;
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

#[derive(Clone, Copy)]
pub(super) struct Nonlinear {
    pub g: f64,
}

impl LaneLaw for Linear {
    #[inline(always)]
    fn feed(&self, v_r: f64, w_r: f64) -> Feed {
        Feed {
            v_r,
            w_r,
            gv: 0.0,
            k1: 0.0,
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
    fn feed(&self, v_r: f64, w_r: f64) -> Feed {
        let (zeta, g) = (self.zeta, self.g);
        Feed {
            v_r,
            w_r,
            gv: g * v_r,
            k1: 2.0 * zeta * (w_r * w_r + g * v_r * v_r).sqrt(),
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
    fn feed(&self, v_r: f64, w_r: f64) -> Feed {
        Feed {
            v_r,
            w_r,
            gv: self.g * v_r,
            k1: 0.0,
        }
    }

    #[inline(always)]
    /// `sin e3` is evaluated here (its quotient by a small `e3` needs it relatively accurate),
    /// and `cos e3` with it.
    fn command<V: Vector>(&self, k: &[V; 6], e: [V; 3], _: V, f: &Feed) -> (V, V) {
        let (sin_e3, cos_e3) = sin_cos(e[2]);
        let v_f = V::splat(f.v_r) * cos_e3;
        (
            v_f + k[0] * e[0],
            V::splat(f.w_r) + V::splat(f.gv) * sinc(e[2], sin_e3) * e[1] + k[5] * e[2],
        )
    }
}
