//! References from user samples: uniformly spaced samples with a documented derivative rule, and
//! explicit arrays.

use super::{check_direction, feedforward, Reference, Shape, STOP_SPEED};
use crate::error::{all_finite, invalid, Result, WmrError};
use crate::math::wrap_angle;
use std::f64::consts::{PI, TAU};

impl Reference {
    /// The sampling step of uniformly spaced times, checked to a relative 1e-6 of the step.
    pub(super) fn uniform_step(t: &[f64], min_len: usize) -> Result<f64> {
        if t.len() < min_len {
            return Err(invalid(
                "t",
                format!("needs at least {min_len} samples, got {}", t.len()),
            ));
        }
        all_finite("t", t)?;
        let n = t.len() - 1;
        let ts = (t[n] - t[0]) / n as f64;
        if ts.is_nan() || ts <= 0.0 {
            return Err(invalid("t", "must be strictly increasing"));
        }
        for k in 0..n {
            let dt = t[k + 1] - t[k];
            if (dt - ts).abs() > 1e-6 * ts {
                return Err(invalid(
                    "t",
                    format!("must be uniformly spaced: step {k} is {dt}, the mean step is {ts}"),
                ));
            }
        }
        Ok(ts)
    }

    pub(super) fn check_same_len(t: &[f64], named: &[(&'static str, &[f64])]) -> Result<()> {
        for (name, a) in named {
            if a.len() != t.len() {
                return Err(invalid(
                    name,
                    format!("has {} samples, t has {}", a.len(), t.len()),
                ));
            }
            all_finite(name, a)?;
        }
        Ok(())
    }

    /// A reference from user samples `(t, x, y[, θ])`, uniformly spaced in `t`.
    ///
    /// Derivative rule (the same as `numpy.gradient(·, ts, edge_order=2)`): second-order central
    /// differences inside, second-order one-sided differences at both ends; `ẍ` is that rule
    /// applied to `ẋ`. Then `v_r, θ_r, w_r` follow SPEC §2. With `theta` given, `θ_r` is `theta`
    /// (wrapped) and `w_r` the same rule applied to the unwrapped `theta`; without it, a sample
    /// slower than [`STOP_SPEED`] is an error, since no heading can be derived there.
    pub fn from_samples(
        t: &[f64],
        x: &[f64],
        y: &[f64],
        theta: Option<&[f64]>,
        direction: i64,
    ) -> Result<Self> {
        let ts = Self::uniform_step(t, 3)?;
        Self::check_same_len(t, &[("x", x), ("y", y)])?;
        if let Some(th) = theta {
            Self::check_same_len(t, &[("theta", th)])?;
        }
        let d = check_direction(direction)?;
        let dx = gradient(x, ts);
        let dy = gradient(y, ts);
        let ddx = gradient(&dx, ts);
        let ddy = gradient(&dy, ts);
        let given_w = theta.map(|th| gradient(&unwrap(th), ts));
        let mut r = Self::empty(ts, d, Shape::Samples, t.len());
        for k in 0..t.len() {
            let (th, v, w) = match (theta, &given_w) {
                (Some(th), Some(gw)) => (
                    wrap_angle(th[k]),
                    d * (dx[k] * dx[k] + dy[k] * dy[k]).sqrt(),
                    gw[k],
                ),
                _ => {
                    let speed = (dx[k] * dx[k] + dy[k] * dy[k]).sqrt();
                    if speed < STOP_SPEED {
                        return Err(WmrError::StopWithoutHeading { t: t[k], speed });
                    }
                    feedforward(dx[k], dy[k], ddx[k], ddy[k], d)
                }
            };
            r.push(t[k], x[k], y[k], th, v, w);
        }
        r.check_finite("t, x and y (their derivatives overflow)")?;
        Ok(r)
    }

    /// A reference from explicit arrays: poses and the feedforward `(v_r, w_r)` at every sample, as a
    /// planner would give them. `θ` is wrapped; nothing is derived.
    pub fn from_arrays(
        t: &[f64],
        x: &[f64],
        y: &[f64],
        theta: &[f64],
        v: &[f64],
        w: &[f64],
    ) -> Result<Self> {
        let ts = Self::uniform_step(t, 2)?;
        Self::check_same_len(
            t,
            &[("x", x), ("y", y), ("theta", theta), ("v", v), ("w", w)],
        )?;
        let d = if v.iter().any(|&v| v < 0.0) {
            -1.0
        } else {
            1.0
        };
        let mut r = Self::empty(ts, d, Shape::Samples, t.len());
        for k in 0..t.len() {
            // Re-wrapping an angle already in range could move its last bit.
            let th = if theta[k] > -PI && theta[k] <= PI {
                theta[k]
            } else {
                wrap_angle(theta[k])
            };
            r.push(t[k], x[k], y[k], th, v[k], w[k]);
        }
        Ok(r)
    }
}

/// `numpy.gradient(a, h, edge_order=2)`.
pub fn gradient(a: &[f64], h: f64) -> Vec<f64> {
    let n = a.len();
    debug_assert!(n >= 3);
    let mut g = vec![0.0; n];
    for k in 1..n - 1 {
        g[k] = (a[k + 1] - a[k - 1]) / (2.0 * h);
    }
    g[0] = (-3.0 * a[0] + 4.0 * a[1] - a[2]) / (2.0 * h);
    g[n - 1] = (3.0 * a[n - 1] - 4.0 * a[n - 2] + a[n - 3]) / (2.0 * h);
    g
}

/// `numpy.unwrap`: removes jumps larger than π between neighbours.
pub fn unwrap(a: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(a.len());
    let mut offset = 0.0;
    for (k, &x) in a.iter().enumerate() {
        if k > 0 {
            let d = x - a[k - 1];
            let dd = (d + PI).rem_euclid(TAU) - PI;
            let dd = if dd == -PI && d > 0.0 { PI } else { dd };
            offset += dd - d;
        }
        out.push(x + offset);
    }
    out
}
