//! The control laws of [`crate::control::Law`] for the lane kernel: the same expressions in the
//! same order, with the vectorisable trigonometry, one type per law so that each lane loop is
//! compiled for one law with no branch inside.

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
}

pub(super) trait LaneLaw: Copy {
    fn feed(&self, v_r: f64, w_r: f64) -> Feed;
    /// `(v, w)` before any limit, as [`crate::control::Law::command`].
    fn command(&self, k: &Gains, e: [f64; 3], f: &Feed) -> (f64, f64);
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
    fn command(&self, k: &Gains, e: [f64; 3], f: &Feed) -> (f64, f64) {
        let v_f = f.v_r * sin_cos(e[2]).1;
        (
            v_f + k[0] * e[0] + k[1] * e[1] + k[2] * e[2],
            f.w_r + k[3] * e[0] + k[4] * e[1] + k[5] * e[2],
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
    fn command(&self, _: &Gains, e: [f64; 3], f: &Feed) -> (f64, f64) {
        let v_f = f.v_r * sin_cos(e[2]).1;
        (v_f + f.k1 * e[0], f.w_r + f.gv * e[1] + f.k1 * e[2])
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
    fn command(&self, k: &Gains, e: [f64; 3], f: &Feed) -> (f64, f64) {
        let v_f = f.v_r * sin_cos(e[2]).1;
        (
            v_f + k[0] * e[0],
            f.w_r + f.gv * sinc(e[2]) * e[1] + k[5] * e[2],
        )
    }
}
